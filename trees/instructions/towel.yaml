# Fold instruction for the simulated towel (world.garments "towel": 0.50 m wide along garment x, 0.30 m along y).
# Lines in garment-frame metres (x to the garment's right = image right, y to its "top" = image up, away from the
# robot); they follow the garment model, so a resized towel keeps its instruction. A line runs start -> end; the part
# LEFT of the travel direction (on screen) is lifted and laid over the other part (perception/folding.py).
# Not the authors' towel.json (vertical midline, then horizontal): in our YuMi model one arm cannot carry a corner
# across the body (y +0.28 -> -0.21 m), so after the horizontal half fold the two sides are folded in as a gate fold
# (each quarter stays on its arm's side). Final size 0.25 x 0.15 m, as with the authors' two halvings.
name: towel
template:
  garment: towel
units: garment_m
alternatives:
  - name: half-then-gate
    lines:
      - [[-0.35, 0.0], [0.35, 0.0]]       # travels right: the far half (image top) folds down onto the near half
      - start: [-0.125, -0.25]          # travels up: the left quarter folds onto the middle
        end: [-0.125, 0.25]
        params: {fold: {approach_height_m: 0.03, approach_height_step_m: 0.0}}
      - start: [0.125, 0.25]            # travels down: the right quarter folds onto the middle
        end: [0.125, -0.25]
        params: {fold: {approach_height_m: 0.03, approach_height_step_m: 0.0}}
# The gates (one-arm folds: both picks lie on one arm's side) are carried and released at 0.03 m, below the half
# fold's 0.04 m (the defaults would give 0.055 / 0.07 m): the corner where a gate's crease crosses the half fold's
# stands lower and the flap's corners land nearer their places. Measured (twenty-first session, docs/evaluation.md)
# on 10 saved flat towel hand-overs x 3 copies half a millimetre apart: the tree's fold 24/30 against 18/30 at the
# defaults (experiments/handover_jitter.yaml), the skills' loop 25/30 against 17/30 (benchmarks/flat_fold.py
# --repeat 3); in 30 full episodes on seeds 30-59 14/30 against 16/30 (experiments/towel_gates.yaml; within noise);
# from the bench's 12 flat poses lying across (not turned) x 3 copies 27/36 against 28/36 (twenty-second session).
