# Instruction for the simulated t-shirt (world.garments "tshirt": body 0.39 m wide, 0.50 m hem to shoulder).
# Lines in garment-frame metres: x to the garment's right (image right), y toward the collar (image up).
template:
  garment: tshirt
units: garment_m
alternatives:
  - name: left-first
    lines:
      - [[-0.11, -0.30], [-0.11, 0.35]]   # travels up (to the collar): the left side folds over
      - [[0.11, 0.35], [0.11, -0.30]]     # travels down: the right side folds over
      - [[-0.40, 0.0], [0.40, 0.0]]       # travels right: the collar half folds down onto the hem half
