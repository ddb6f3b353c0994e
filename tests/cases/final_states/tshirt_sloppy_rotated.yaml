# expect success: folded, 1 cm node noise, rotated by 40 deg and shifted on the table
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: success
layout: {fold: [0, 1, 2], noise_m: 0.01, yaw_deg: 40, shift_m: [0.03, -0.06]}
