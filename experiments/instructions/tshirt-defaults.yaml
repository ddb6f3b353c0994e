# The t-shirt's instruction (trees/instructions/tshirt.yaml) WITHOUT its fold settings (params): the defaults every
# garment had before the seventeenth session, for experiments/tshirt_settings.yaml's comparison. Keep the lines in step.
# Fold instruction for the simulated t-shirt (world.garments "tshirt": body 0.39 m wide, 0.50 m hem to shoulder,
# 0.63 m sleeve to sleeve). Lines in garment-frame metres: x to the garment's right (image right), y toward the
# collar (image up, away from the robot). The authors' shirt.json folds at template x = 380 / 629 px, i.e. about
# 0.28 / 0.72 of the body width; here +-0.11 m of the 0.39 m body. Start -> end; the part LEFT of the travel
# direction is lifted and laid over the base. Alternatives as in shirt.json (left sleeve first / right first).
name: tshirt-defaults
template:
  garment: tshirt
units: garment_m
alternatives:
  - name: left-sleeve-first
    lines:
      - [[-0.11, -0.30], [-0.11, 0.35]]   # travels up (to the collar): the left sleeve + side fold over
      - [[0.11, 0.35], [0.11, -0.30]]     # travels down: the right sleeve + side fold over
      - [[-0.40, 0.0], [0.40, 0.0]]       # travels right: the collar half folds down onto the hem half
  - name: right-sleeve-first
    lines:
      - [[0.11, 0.35], [0.11, -0.30]]
      - [[-0.11, -0.30], [-0.11, 0.35]]
      - [[-0.40, 0.0], [0.40, 0.0]]
