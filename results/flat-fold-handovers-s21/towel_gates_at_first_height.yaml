name: towel_low
template:
  garment: towel
units: garment_m
alternatives:
  - name: half-then-gate
    lines:
      - [[-0.35, 0.0], [0.35, 0.0]]
      - start: [-0.125, -0.25]
        end: [-0.125, 0.25]
        params: {fold: {approach_height_step_m: 0.0}}
      - start: [0.125, 0.25]
        end: [0.125, -0.25]
        params: {fold: {approach_height_step_m: 0.0}}
