# The 2-second-fold template for the simulated t-shirt: the authors' 2s.json line (template x = 629 px, collar to
# hem) in garment metres, on either side of the body. perception/two_second.py takes p1 where the line enters the
# shirt (shoulder) and p2 where it leaves (hem); the skill's LEFT arm grasps p1 and the right arm pinches the middle,
# so the executive's facade takes the line whose p1 lies on the robot's left (image left) after registration: with
# the authors' right-hand line on an upright shirt the left wrist crossed the right one (link_6 l/r collision in the
# 2026-12-15 sim run). The executive looks this file up as "2s-<garment>" before the authors' "2s" (real shirt).
name: 2s-tshirt
template:
  garment: tshirt
units: garment_m
alternatives:
  - name: left-side
    lines:
      - [[-0.11, 0.35], [-0.11, -0.30]]
  - name: right-side
    lines:
      - [[0.11, 0.35], [0.11, -0.30]]
