# Fold instruction for the simulated unseen t-shirt (world.garments "tshirt_unseen": body 0.44 m wide, 0.54 m hem to
# shoulder, 0.72 m sleeve to sleeve): tshirt.yaml's lines scaled to the larger body (+-0.125 m). Garment metres.
name: tshirt_unseen
template:
  garment: tshirt_unseen
units: garment_m
alternatives:
  - name: left-sleeve-first
    lines:
      - [[-0.125, -0.30], [-0.125, 0.38]]   # travels up (to the collar): the left sleeve + side fold over
      - [[0.125, 0.38], [0.125, -0.30]]     # travels down: the right sleeve + side fold over
      - [[-0.45, 0.0], [0.45, 0.0]]       # travels right: the collar half folds down onto the hem half
  - name: right-sleeve-first
    lines:
      - [[0.125, 0.38], [0.125, -0.30]]
      - [[-0.125, -0.30], [-0.125, 0.38]]
      - [[-0.45, 0.0], [0.45, 0.0]]
