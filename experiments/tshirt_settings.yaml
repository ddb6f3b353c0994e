# The t-shirt's own fold settings (trees/instructions/tshirt.yaml params, seventeenth session) against the defaults,
# in full episodes on the same seeds (heuristic smoothing, instruction fold), each hand-over saved:
#   python -m executive bench experiments/tshirt_settings.yaml --workers 2 --save-handover results/handover-states-tshirt
name: tshirt_settings
doc: The t-shirt's instruction fold with its own fold settings and with the defaults, full episodes.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
cells:
  - name: tshirt-own-settings
    method: Heuristic (image only), the t-shirt instruction's own fold settings (the default since the 17th session)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: heuristic
  - name: tshirt-default-settings
    method: the same with the defaults' fold settings (the instruction's lines without its params)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: heuristic
    instruction: instructions/tshirt-defaults.yaml
    judge_with: tshirt
