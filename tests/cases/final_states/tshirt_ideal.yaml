# expect success: the t-shirt folded exactly along the three lines
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: success
layout: {fold: [0, 1, 2]}
