# The towel's fold alone, on what smoothing handed over: every trial starts from its seed's saved hand-over state
# (the cloth where the fold began in a full episode), so the cells differ only in how they fold.
#   python -m executive bench experiments/short_edges.yaml --cells cornerfling092 --seed 0 --episodes 30 \
#       --save-handover results/handover-states-towel      # once (committed): 30 full episodes, 23 hand-overs
#   python -m executive bench experiments/handover_fold.yaml --start-states results/handover-states-towel
# Seeds whose episode never handed over (it ran out of the horizon) are skipped. Measured (fifteenth session, 23
# states): default 10/23 (the episodes themselves: 11 of these 23, 7 the same), heights flat 12/23, all at 0.03 m
# 14/23 -- which in full episodes on seeds 30-59 read 8/30 against 10/30 (experiments/fold_height.yaml): a
# hand-over replayed keeps its verdict only 16 times in 23, so fold variants need both. Sixteenth session: the
# crossing arm rolled for the gates 7/23, the side move before them 5/23 (both left off).
name: handover_fold
doc: The towel's instruction fold from saved hand-over states (the fold alone), default and variants.
backend: sim
episodes: 30
seed: 0
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: handover-default
    method: Heuristic (image only), the default fold, from the hand-over states
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
  - name: handover-height-step0
    method: the same, every fold carried and released at the first fold's height (approach_height_step_m 0)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    skill_params: {fold: {approach_height_step_m: 0.0}}
  - name: handover-height-003
    method: the same, every fold at 0.03 m (approach_height_m 0.03, step 0)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    skill_params: {fold: {approach_height_m: 0.03, approach_height_step_m: 0.0}}
  - name: handover-cross-roll
    method: the same, a gate the arms cannot fold together unrolled tried with the crossing arm rolled (cross_roll_rad)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    skill_params: {fold: {cross_roll_rad: [0.25, -0.25, 0.45, -0.45]}}
  - name: handover-side-move
    method: the same, a side fold (the gates) first moved toward the middle (side_move_before_fold)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    params: {side_move_before_fold: true}
  - name: handover-fold-stops
    method: the same, the fold's carry stopping at each of its waypoints (carry_zone_m 0; moves blended at z15)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    skill_params: {fold: {carry_zone_m: 0.0}}
  - name: handover-all-stops
    method: the same, every waypoint a stop (fold and move zones 0, as before the nineteenth session)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    skill_params: {fold: {carry_zone_m: 0.0}, move: {zone_m: 0.0}}
