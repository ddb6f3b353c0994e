# expect success: the towel folded in quarters, turned by 90 deg
garment: towel
instruction: experiments/instruction_towel_sim.yaml
expect: success
layout: {fold: [0, 1], yaw_deg: 90, noise_m: 0.008}
