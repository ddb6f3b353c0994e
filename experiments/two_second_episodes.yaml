# The 2-second fold strategy end to end with the default (image-only heuristic) policy on the t-shirt, 15 trials.
#   python -m executive bench experiments/two_second_episodes.yaml --workers 2
name: two_second_episodes
doc: The 2-second fold tree with the heuristic policy on the t-shirt, judged as the t-shirt instruction.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
cells:
  - name: heuristic-2s-tshirt
    method: Heuristic (image only)
    approach: 2-second fold
    tree: trees/two_second_fold.yaml
    garment: tshirt
    policy: heuristic
    instruction: {tshirt: ""}   # the tree's own '2s' template
    judge_with: trees/instructions/tshirt.yaml   # success = the folded state of the t-shirt instruction
