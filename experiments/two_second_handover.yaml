# The 2-second fold alone, by its tree (trees/two_second_fold.yaml), from saved t-shirt states: the shirts the
# smoothing handed over in earlier episodes (results/handover-states-tshirt, 11 of seeds 0-14) or flat poses
# (results/flat-states-tshirt, 12). The tree's smoothing finds each state Sufficiently Smoothed or smooths it first.
#   python -m executive bench experiments/two_second_handover.yaml --start-states results/handover-states-tshirt
#   python -m executive bench experiments/two_second_handover.yaml --start-states results/flat-states-tshirt --episodes 12
name: two_second_handover
doc: The 2-second fold by its tree from saved t-shirt hand-overs or flat poses, judged as the t-shirt instruction.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
cells:
  - name: two-second-heuristic-tshirt
    method: Heuristic (image only)
    approach: 2-second fold
    tree: trees/two_second_fold.yaml
    garment: tshirt
    policy: heuristic
    instruction: {tshirt: ""}   # the tree's own '2s' template
    judge_with: trees/instructions/tshirt.yaml   # success = the folded state of the t-shirt instruction
