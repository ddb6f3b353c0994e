# The heuristic towel instruction fold with the garment centred in y before folding (tree param centre_before_fold:
# by the turn or a y-only move), seeds 0-29:
#   python -m executive bench experiments/centring.yaml --workers 2
# Run at commit 901cf2f, where the centring was the default (the cell's params came later): 1/30. It ships off.
# Fourteenth session (commit 9d45746, --seed 30, short-edge corner flings up to 0.92): 10/30, the same as without it.
# The same cell without the centring (commit d558efa, the lower fold heights already in) is
# results/sim-2026-12-19-s8-fold-height (experiments/fold_height.yaml): 4/30. From flat (benchmarks/flat_fold.py,
# the towel lying along x at y 0.06-0.12 m, turned first) the centring passes the fold rule where 6-12 cm off the
# middle passed 4/12; see docs/evaluation.md, eighth session.
name: centring
doc: The heuristic towel instruction fold, centred in y before folding, seeds 0-29.
backend: sim
episodes: 30
seed: 0
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel-centred
    method: Heuristic (image only), centred in y before folding
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    params: {centre_before_fold: true}
