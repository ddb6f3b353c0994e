# The shipped towel instruction (trees/instructions/towel.yaml) with its two gates (one-arm folds) carried and
# released at 0.03 m instead of the defaults' 0.055 / 0.07 m (the half fold keeps 0.04 m). Twenty-first session:
# on the 30 saved towel hand-overs that lay flat the skills' fold loop passes 25/30 against 21/30
# (results/flat-fold-handovers-s21); in full episodes on seeds 30-59 (experiments/towel_gates.yaml) the tree's fold
# passed 14/30 against 16/30; on 10 flat hand-overs x 3 copies the tree's fold 24/30 against 18/30
# (experiments/handover_jitter.yaml). Shipped since as trees/instructions/towel.yaml's gate settings; this file keeps
# the run reproducible.
name: towel-gates-003
template:
  garment: towel
units: garment_m
alternatives:
  - name: half-then-gate
    lines:
      - [[-0.35, 0.0], [0.35, 0.0]]
      - start: [-0.125, -0.25]
        end: [-0.125, 0.25]
        params: {fold: {approach_height_m: 0.03, approach_height_step_m: 0.0}}
      - start: [0.125, 0.25]
        end: [0.125, -0.25]
        params: {fold: {approach_height_m: 0.03, approach_height_step_m: 0.0}}
