# Sufficiently Smoothed only when the towel also lies flat by depth (twentieth session): of the 23 saved towel
# hand-overs (results/handover-states-towel), the 16 handed over at coverage >= 0.988 lie flat (no mask pixel more
# than 8 mm above the garment's median height; corner error at hand-over <= 0.3 cm) and 9 of them passed the fold
# rule when folded again; the 7 at 0.93-0.96 have 2.5-8.5 % of the mask standing up (corner error 2.8-5.9 cm) and 1
# passed. done_max_raised holds back the declaration while more than that fraction stands up (at most twice an
# episode: the template's unfolds, else a right-angle corner fling), seeds 30-59 as experiments/towel_default.yaml:
#   python -m executive bench experiments/raised_done.yaml --workers 2
name: raised_done
doc: The towel's Sufficiently Smoothed with and without the depth check that nothing stands up.
backend: sim
episodes: 30
seed: 30
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel
    method: Heuristic (image only), as shipped
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
  - name: heuristic-towel-raised-done
    method: Heuristic (image only), done also needs at most 1 % of the mask 8 mm above its median height
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {done_max_raised: 0.01}
