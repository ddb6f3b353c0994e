# expect failure: a folded-size heap, but crumpled (smooth 8 cm displacement field)
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: keypoint
layout: {fold: [0, 1, 2], warp_m: 0.08}
