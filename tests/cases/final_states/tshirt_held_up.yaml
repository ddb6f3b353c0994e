# expect failure: folded shape, but still lifted 15 cm (held by a gripper)
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: not resting
layout: {fold: [0, 1, 2], lift_m: 0.15}
