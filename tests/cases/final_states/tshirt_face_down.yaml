# expect success: a garment lying face-down folds into the mirror image of the target
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: success
layout: {fold: [0, 1, 2], mirror: true, yaw_deg: -20, noise_m: 0.005}
