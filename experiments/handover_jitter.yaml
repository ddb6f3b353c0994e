# The tree's towel fold from 10 saved flat hand-overs, each three times: as saved and moved rigidly by 0.5 mm in two
# seeded directions (results/handover-states-towel-jitter, made with benchmarks/flat_fold.py's `repeated`; trial k is
# start k // 3, copy k % 3): one verdict per start says little about a fold setting, the cloth being chaotic.
#   python -m executive bench experiments/handover_jitter.yaml --workers 2 --start-states results/handover-states-towel-jitter
# Twenty-first session (commit d00d79b, 12:27-12:40 UTC): the gates at the defaults' heights 18/30, at 0.03 m
# 24/30 (results/sim-2026-12-25-s21-handover-jitter). The second cell's settings ship since; the first cell keeps
# the old heights through experiments/instructions/towel-gates-defaults.yaml.
name: handover_jitter
doc: The tree's towel fold from 10 flat hand-overs x 3 rigid copies (0.5 mm apart), default vs the gates at 0.03 m.
backend: sim
episodes: 30
seed: 0
horizon: 10
cells:
  - name: handover-default
    method: the tree's fold, the gates at the defaults' heights (shipped until the twenty-first session)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    instruction: instructions/towel-gates-defaults.yaml
    judge_with: towel
  - name: handover-gates003
    method: the tree's fold, gates carried and released at 0.03 m
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    instruction: instructions/towel-gates-003.yaml
    judge_with: towel
