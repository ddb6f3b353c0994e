# expect failure: the nodes are folded but the final image shows no garment (e.g. dropped out of view)
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: mask IoU
layout: {fold: [0, 1, 2], mask: empty}
