# Fold instruction for the simulated t-shirt (world.garments "tshirt": body 0.39 m wide, 0.50 m hem to shoulder,
# 0.63 m sleeve to sleeve). Lines in garment-frame metres: x to the garment's right (image right), y toward the
# collar (image up, away from the robot). The authors' shirt.json folds at template x = 380 / 629 px, i.e. about
# 0.28 / 0.72 of the body width; here +-0.11 m of the 0.39 m body. Start -> end; the part LEFT of the travel
# direction is lifted and laid over the base. Alternatives as in shirt.json (left sleeve first / right first).
name: tshirt
template:
  garment: tshirt
units: garment_m
alternatives:
  - name: left-sleeve-first
    lines:
      - [[-0.11, -0.30], [-0.11, 0.35]]   # travels up (to the collar): the left sleeve + side fold over
      - [[0.11, 0.35], [0.11, -0.30]]     # travels down: the right sleeve + side fold over
      - start: [-0.40, 0.0]               # travels right: the collar half folds down onto the hem half,
        end: [0.40, 0.0]
        params:                           # held at 0.15 / 0.85 of the strip's far edge (this line only: a
          long_fold_edge_picks: [0.15, 0.85]  # shirt handed over turned has long side folds)
  - name: right-sleeve-first
    lines:
      - [[0.11, 0.35], [0.11, -0.30]]
      - [[-0.11, -0.30], [-0.11, 0.35]]
      - start: [-0.40, 0.0]
        end: [0.40, 0.0]
        params: {long_fold_edge_picks: [0.15, 0.85]}
# How to fold this shirt (skills.instruction_fold.InstructionFoldParams fields; the towel keeps the defaults).
# Measured from flat (benchmarks/flat_fold.py --garment tshirt --per-line, 12 poses, docs/evaluation.md, sixteenth
# and seventeenth sessions): together these pass the fold rule 1/12 against 0/12 at the defaults (IoU median 0.73 vs
# 0.63, worst keypoint median 8.8 vs 22.4 cm); on the towel's saved hand-overs the same settings fold 11/23 vs 14/23,
# so they are the shirt's, not everyone's.
params:
  move_before_fold: false            # the reference's move drags the shirt ~3 cm below the side folds' band
  long_fold_band_x_m: [0.15, 0.64]   # two hands >= 16 cm apart reach a long fold's far edge at x 0.64 m
  long_fold_line_x_m: 0.40           # the half fold's line moved to x 0.40 m (not the band's middle, 0.375)
  fold:
    approach_height_step_m: 0.0      # every line carried at the first line's height (0.04 m)
