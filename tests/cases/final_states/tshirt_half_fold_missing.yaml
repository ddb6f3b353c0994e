# expect failure: both sides folded, the last (collar onto hem) fold missing
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: keypoint
layout: {fold: [0, 1]}
