# Does moving a side fold toward the middle first (trees' param side_move_before_fold) help the towel's folds?
#   python -m executive bench experiments/side_move.yaml --workers 2
# Seeds 15-29; seeds 0-14 of the same two arms are results/sim-2026-12-15-s6heur (off, the heuristic towel cell) and
# results/sim-2026-12-15-s7towel-side (on). From flat the move passes the fold rule 4/12 vs 0/12
# (benchmarks/flat_fold.py --param side_move_before_fold=true); see docs/evaluation.md, seventh session.
name: side_move
doc: The heuristic towel instruction fold with and without the side move before its gate folds.
backend: sim
episodes: 15
seed: 15
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel-side-off
    method: Heuristic (image only)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    params: {side_move_before_fold: false}
  - name: heuristic-towel-side-on
    method: Heuristic, side move
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    params: {side_move_before_fold: true}
