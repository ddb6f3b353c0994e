# The towel instruction as it shipped until the twenty-first session: the same lines as trees/instructions/towel.yaml,
# the gates at the defaults' fold heights (0.055 / 0.07 m), for the comparisons that measured the change
# (experiments/handover_jitter.yaml).
name: towel-gates-defaults
template:
  garment: towel
units: garment_m
alternatives:
  - name: half-then-gate
    lines:
      - [[-0.35, 0.0], [0.35, 0.0]]
      - [[-0.125, -0.25], [-0.125, 0.25]]
      - [[0.125, 0.25], [0.125, -0.25]]
