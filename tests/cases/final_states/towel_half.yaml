# expect failure: the towel folded once (half), the second fold missing
garment: towel
instruction: experiments/instruction_towel_sim.yaml
expect: failure
reason: keypoint
layout: {fold: [0]}
