# The towel's corner flings by a short edge first (fourteenth session), seeds 30-59 as experiments/towel_default.yaml:
#   python -m executive bench experiments/short_edges.yaml --workers 2
# Flung from flat (benchmarks: the towel laid at six poses, ground-truth corners), the towel held by a short edge's
# two corners lands spread and centred (coverage 0.95-0.96, flat, centroid x 0.37 m), by a long edge's at 0.70-0.84
# (centroid 0.29 m, none flat), by a diagonal at 0.39-0.54 (0.26 m); traced episodes that ran out of the horizon
# flung long edges and diagonals again and again and landed near the robot's base. The ranking
# (models.heuristic_corners.right_angle_pairs' short_px, pair_kind) is the default; corner_short_edges_first: false
# is the order before (the straightest pair first, whatever it spans: the thirteenth session's 7/30 at 911f618).
# Run at commit 48cb1b1 (seeds 30-59, both cells; --seed 0 --cells heuristic-towel-short-edges-cornerfling092), when
# corner_fling_below defaulted to 0.8; the second cell's 0.92 is the default since (both cells name theirs).
name: short_edges
doc: The towel's corner flings, a short edge's corners first; with corner flings up to the done coverage.
backend: sim
episodes: 30
seed: 30
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel-short-edges
    method: Heuristic (image only), a short edge's corners flung first, corner flings below coverage 0.8
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {corner_fling_below: 0.8}
  - name: heuristic-towel-short-edges-cornerfling092
    method: Heuristic (image only), short edges first, a corner fling before a pull up to coverage 0.92 (the default)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {corner_fling_below: 0.92}
  # the fold passes two thirds of the towels handed over at coverage >= 0.98 (23 of 35 in the two runs above) and a
  # fifth at 0.92-0.98 (4 of 21): smoothing on to 0.96 with the better flings. Run at 9d45746: 6/30, 17 out of the
# horizon, 4 of 9 handed over at >= 0.98 passed; left off
  - name: heuristic-towel-short-edges-done096
    method: Heuristic (image only), short edges first, corner flings up to 0.92, done at coverage 0.96
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {done_coverage: 0.96}
