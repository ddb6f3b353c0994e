# Fold instruction for the simulated towel (world.garments "towel": 0.50 m wide, 0.30 m deep), in garment metres
# (x to the garment's right = image right, y to its far edge = image up). Used by experiments/paper.yaml and by
# the fold-success rule; the part LEFT of a line's travel direction (on screen) folds over.
template:
  garment: towel
units: garment_m
alternatives:
  - name: halves
    lines:
      - [[0.0, -0.25], [0.0, 0.25]]     # travels up: the left half folds onto the right half
      - [[-0.35, 0.0], [0.35, 0.0]]     # travels right: the far half folds down onto the near half
