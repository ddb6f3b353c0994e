# The experiments of the paper (Sec. "Experiments", Table I and the smoothing figure), in simulation.
#   python -m executive bench experiments/paper.yaml            # 15 trials per cell (the paper's protocol)
#   python -m executive bench experiments/paper.yaml --quick    # 2 trials per cell, towel and t-shirt only
# Network policies need a trained BiMaMa-Net checkpoint (python -m models train ...); without one their cells are
# reported as skipped and the others run. The oracle and heuristic cells need no network.
name: paper
doc: BiMaMa-Net vs Max Value Map, instruction / 2-second / fling-to-fold, unseen garments, smoothing baselines.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [towel, tshirt]}
defaults:
  checkpoint: models/checkpoints/bimama_cpu.pt   # the CPU-trained BiMaMa-Net (models/); replace with a better one
  # the trees' own instructions (trees/instructions/<garment>.yaml), as `python -m executive run` folds them
  instruction:
    tshirt: ""
    tshirt_unseen: trees/instructions/tshirt.yaml   # the paper: the t-shirt's template for the unseen shirt
    towel: ""
cells:
  - name: maxvaluemap-instruction-tshirt
    method: Max Value Map
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: max_value_map
    paper: {smoothing_actions: [5.1, 0.5], duration_s: [133.9, 7.4], success: 0.80, cycle_s: [167.4, 9.2],
            fph: [21.5, 1.2]}
  - name: bimama-instruction-tshirt
    method: BiMaMa-Net
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: bimama
    paper: {smoothing_actions: [3.0, 0.4], duration_s: [108.7, 7.3], success: 0.93, cycle_s: [116.9, 7.9],
            fph: [30.8, 2.1]}
  - name: bimama-2s-tshirt
    method: BiMaMa-Net
    approach: 2-second fold
    tree: trees/two_second_fold.yaml
    garment: tshirt
    policy: bimama
    instruction: {tshirt: ""}   # the tree's own '2s' template
    judge_with: trees/instructions/tshirt.yaml   # success = the folded state of the t-shirt instruction
    paper: {smoothing_actions: [3.0, 0.4], duration_s: [97.3, 4.8], success: 0.53, cycle_s: [182.4, 5.4],
            fph: [19.7, 0.6]}
  - name: bimama-f2f-tshirt
    method: BiMaMa-Net
    approach: Fling-to-fold
    tree: trees/fling_to_fold.yaml
    garment: tshirt
    policy: bimama
    paper: {smoothing_actions: [1.8, 0.2], duration_s: [81.7, 4.3], success: 0.93, cycle_s: [87.9, 4.7],
            fph: [40.9, 2.2]}
  - name: bimama-instruction-towel-unseen
    method: BiMaMa-Net
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: bimama
    paper: {smoothing_actions: [1.7, 0.2], duration_s: [59.2, 3.8], success: 0.87, cycle_s: [68.1, 4.4],
            fph: [52.9, 3.4]}
  - name: bimama-instruction-tshirt-unseen
    method: BiMaMa-Net
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt_unseen
    policy: bimama
    paper: {smoothing_actions: [4.8, 0.4], duration_s: [141.1, 8.7], success: 0.80, cycle_s: [176.3, 10.9],
            fph: [20.4, 1.3]}
  - name: onlyflings-tshirt          # smoothing-figure baseline
    method: Only Flings
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: only_flings
    table: false
  # Policies without a network (not in the paper): what runs today, same trees, same seeds.
  - name: heuristic-instruction
    method: Heuristic (image only)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: [tshirt, towel, tshirt_unseen]
    policy: heuristic
  - name: heuristic-f2f
    method: Heuristic (image only)
    approach: Fling-to-fold
    tree: trees/fling_to_fold.yaml
    garment: tshirt
    policy: heuristic
  - name: oracle-instruction
    method: Oracle (sim ground truth)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: [tshirt, towel, tshirt_unseen]
    policy: oracle
