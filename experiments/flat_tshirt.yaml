# The t-shirt's fold alone, from flat, by the tree (trees/instruction_fold.yaml: its smoothing hands a flat shirt straight to the fold): every trial starts from a flat pose saved
# by benchmarks/flat_fold.py (the same 12 poses its skills loop folds), so the tree and the loop can be compared.
#   python benchmarks/flat_fold.py --garment tshirt --save-states results/flat-states-tshirt     # once
#   python -m executive bench experiments/flat_tshirt.yaml --start-states results/flat-states-tshirt
name: flat_tshirt
doc: The t-shirt's instruction fold by the tree, from 12 flat poses (the fold alone).
backend: sim
episodes: 12
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
cells:
  - name: flat-tree-tshirt
    method: The tree's fold with the t-shirt instruction's own settings (trees/instructions/tshirt.yaml params)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: heuristic
