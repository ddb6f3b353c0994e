# The towel's gate folds released lower (experiments/instructions/towel-gates-003.yaml) in full episodes on seeds
# 30-59, against the shipped instruction (the first cell of experiments/raised_done.yaml, the twentieth session's
# run at commit a19d578: the smoothing is the same trial for trial, only the fold differs):
#   python -m executive bench experiments/towel_gates.yaml --workers 2
# Twenty-first session: 14/30, 20.4 FPH against 16/30, 23.3 (results/sim-2026-12-25-s21-gates003-towel). These
# settings ship since (trees/instructions/towel.yaml), so the cell now folds as the default does.
name: towel_gates
doc: The towel's gates carried and released at 0.03 m, full episodes on seeds 30-59.
backend: sim
episodes: 30
seed: 30
horizon: 10
quick: {episodes: 2, garments: [towel]}
cells:
  - name: heuristic-towel-gates003
    method: Heuristic (image only), the gates carried and released at 0.03 m
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    instruction: instructions/towel-gates-003.yaml
    judge_with: towel
