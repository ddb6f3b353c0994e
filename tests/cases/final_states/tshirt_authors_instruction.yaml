# expect success: the authors' shirt.json (registered onto the simulated t-shirt) folded along its alternative 0
garment: tshirt
instruction: tests/data/speedfolding/shirt.json
expect: success
layout: {fold: [0, 1, 2], noise_m: 0.008}
