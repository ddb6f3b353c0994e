# The towel instruction fold with the fold heights of skills.fold.FoldParams.approach_height_step_m = 0.015 (the
# default since the eighth session; the reference's 0.03 before), seeds 0-29:
#   python -m executive bench experiments/fold_height.yaml --workers 2
# The same cell at 0.03 is results/sim-2026-12-15-s6heur (seeds 0-14, commit 464b0d6: 1/15) and
# results/sim-2026-12-15-s7side-move, cell heuristic-towel-side-off (seeds 15-29, commit 8b53d70: 1/15). From flat
# (benchmarks/flat_fold.py) 0.015 passes the fold rule 7/12 vs 0/12 (10/12 vs 3/12 when turned first); see
# docs/evaluation.md, eighth session.
name: fold_height
doc: The heuristic towel instruction fold at the lower fold heights, seeds 0-29.
backend: sim
episodes: 30
seed: 0
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel-fold-h015
    method: Heuristic (image only), fold heights 0.04 + 0.015 i
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
  # fifteenth session: every fold carried and released at 0.03 m (h = 0.03 for every line, released at 0.015 m):
  # from the 23 saved hand-overs (experiments/handover_fold.yaml) 14/23 against 10/23 at the defaults, but in full
  # episodes on seeds 30-59 (--seed 30, commit bf5b95a) 8/30 against 10/30: 11 towels gained and 9 lost over both,
  # the defaults stay (docs/evaluation.md, fifteenth session)
  - name: heuristic-towel-fold-h003
    method: Heuristic (image only), every fold at 0.03 m
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    skill_params: {fold: {approach_height_m: 0.03, approach_height_step_m: 0.0}}
