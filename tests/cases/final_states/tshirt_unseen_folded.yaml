# expect success: the unseen (larger) t-shirt folded with the same instruction (registered onto it)
garment: tshirt_unseen
instruction: tests/data/instructions/tshirt-sim.yaml
expect: success
layout: {fold: [0, 1, 2], noise_m: 0.01, yaw_deg: 10}
