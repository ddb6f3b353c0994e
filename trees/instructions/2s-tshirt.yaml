# The 2-second-fold template for the simulated t-shirt: the authors' 2s.json line (template x = 629 px, collar to
# hem), mirrored to garment x = -0.11 m (image left = the robot's left, +y). perception/two_second.py takes p1 where
# the line enters the shirt (shoulder) and p2 where it leaves (hem); the skill's LEFT arm grasps p1 and the right arm
# pinches the middle, so with the authors' right-hand line the left wrist crossed the right one (link_6 l/r
# collision, 2026-12-15 sim run). The executive looks this file up as "2s-<garment>" before the authors' "2s".
name: 2s-tshirt
template:
  garment: tshirt
units: garment_m
alternatives:
  - name: left-side
    lines:
      - [[-0.11, 0.35], [-0.11, -0.30]]
