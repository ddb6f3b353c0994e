# The heuristic's towel instruction fold as it ships (eleventh session: right-angle corner flings grasped at the
# vertex, smoothed on to coverage 0.92, template unfolds), on seeds 30-59, which no tuning run used:
#   python -m executive bench experiments/towel_default.yaml --workers 2
# experiments/corner_flings.yaml holds the runs on seeds 0-29 that chose these settings; since the fourteenth session
# the corner flings hold a short edge's corners first and are proposed up to coverage 0.92
# (experiments/short_edges.yaml).
name: towel_default
doc: The heuristic towel instruction fold as it ships, on fresh seeds 30-59.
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
