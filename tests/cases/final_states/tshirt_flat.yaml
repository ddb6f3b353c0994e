# expect failure: smoothed but never folded
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: mask IoU
layout: {fold: []}
