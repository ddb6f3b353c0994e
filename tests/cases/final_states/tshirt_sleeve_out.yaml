# expect failure: folded, but the left sleeve slid back out (nodes within 9 cm of its cuff at their flat place)
garment: tshirt
instruction: tests/data/instructions/tshirt-sim.yaml
expect: failure
reason: keypoint sleeve_left
layout: {fold: [0, 1, 2], unfold_near: {keypoint: sleeve_left, radius_m: 0.09}}
