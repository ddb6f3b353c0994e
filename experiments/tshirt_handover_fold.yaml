# The t-shirt's fold alone, on what smoothing handed over: every trial starts from its seed's saved hand-over state
# (results/handover-states-tshirt, from experiments/tshirt_settings.yaml's episodes), so the cells differ only in how
# they fold: the t-shirt instruction's own settings, the defaults, and the own settings with one of them undone.
#   python -m executive bench experiments/tshirt_handover_fold.yaml --start-states results/handover-states-tshirt
# Seeds whose episode never handed over are skipped.
name: tshirt_handover_fold
doc: The t-shirt's instruction fold from saved hand-over states, its own settings, the defaults, one setting undone.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
defaults:
  approach: Instruction
  tree: trees/instruction_fold.yaml
  garment: tshirt
  policy: heuristic
cells:
  - name: ho-own
    method: the t-shirt instruction's own fold settings (the default)
  - name: ho-defaults
    method: the defaults' fold settings (the same lines without params)
    instruction: instructions/tshirt-defaults.yaml
    judge_with: tshirt
  - name: ho-own-move-before-fold
    method: own settings, with the reference's move before each line
    fold_settings: {move_before_fold: true}
  - name: ho-own-band-060
    method: own settings, the long band back to x 0.15-0.60 m
    fold_settings: {long_fold_band_x_m: [0.15, 0.60]}
  - name: ho-own-line-0375
    method: own settings, the half fold's line to x 0.375 m
    fold_settings: {long_fold_line_x_m: 0.375}
  - name: ho-own-no-edge-picks
    method: own settings, the half fold held at the largest quadrilateral (no edge picks)
    fold_settings: {long_fold_edge_picks: []}
  - name: ho-own-height-step
    method: own settings, later folds carried higher (approach_height_step_m 0.015, the towel's)
    skill_params: {fold: {approach_height_step_m: 0.015}}
