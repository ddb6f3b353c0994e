# expect failure: the right side never folded in (lines 1 and 3 only)
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: keypoint
layout: {fold: [0, 2]}
