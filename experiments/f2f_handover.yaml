# The fling-to-fold tree (trees/fling_to_fold.yaml) from saved t-shirt states: the shirts the smoothing handed over
# in earlier episodes (results/handover-states-tshirt, 11 of seeds 0-14) or flat poses (results/flat-states-tshirt,
# 12). The policy is offered the fling-to-fold on the first look; the remaining lines follow it.
#   python -m executive bench experiments/f2f_handover.yaml --start-states results/handover-states-tshirt
#   python -m executive bench experiments/f2f_handover.yaml --start-states results/flat-states-tshirt --episodes 12
name: f2f_handover
doc: The fling-to-fold tree from saved t-shirt hand-overs or flat poses, judged as the t-shirt instruction.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
cells:
  - name: f2f-heuristic-tshirt
    method: Heuristic (image only)
    approach: Fling-to-fold
    tree: trees/fling_to_fold.yaml
    garment: tshirt
    policy: heuristic
