# The towel instruction fold with the heuristic's right-angle corner flings (models.heuristic_corners, since the
# ninth session), seeds 0-29:
#   python -m executive bench experiments/corner_flings.yaml --workers 2
# Since the eleventh session the towel's default is done at 0.92, so the first cell is run with done_coverage 0.80
# to stay the cell it was (the heuristic's default until then).
# The same cell before them is results/sim-2026-12-19-s8-fold-height (commit d558efa: 4/30). One fling from the
# crumpled start (benchmarks/fling.py --grasp heuristic, seeds 0-19) lands at coverage 0.61 on average vs 0.52
# before, 0.64 with the corners grasped at the vertex (eleventh session); see docs/evaluation.md.
name: corner_flings
doc: The heuristic towel instruction fold with right-angle corner flings, seeds 0-29.
backend: sim
episodes: 30
seed: 0
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel-corners
    method: Heuristic (image only), right-angle corner flings
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {done_coverage: 0.80}
  # Towels handed over to the fold at coverage >= 0.92 passed the rule 4 of 11 times in the cell above (tenth
  # session), below 0.92 none of 12; with the corners grasped at the vertex (eleventh session, 7/30) 6 of 8 handed
  # over at >= 0.98 passed, 1 of 8 at 0.92-0.98, none below: the same cell smoothed on to 0.92 (9/30, the default
  # since) and to 0.96 (6/30).
  - name: heuristic-towel-corners-done092
    method: Heuristic (image only), right-angle corner flings, done at 0.92
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {done_coverage: 0.92}
  - name: heuristic-towel-corners-done096
    method: Heuristic (image only), right-angle corner flings, done at 0.96
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {done_coverage: 0.96}
  # The pick-and-places of a towel spread beyond the corner flings (coverage 0.80-0.92) as the template's unfolds of
  # what it shows missing (a corner folded over), before the plain rule's pull of the most folded-in side.
  - name: heuristic-towel-corners-done092-unfolds
    method: Heuristic (image only), right-angle corner flings, done at 0.92, template unfolds
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {done_coverage: 0.92, corner_unfolds: true}
