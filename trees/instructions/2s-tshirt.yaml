# The 2-second-fold template for the simulated t-shirt: the authors' 2s.json line (template x = 629 px, top to
# bottom) in garment metres. perception/two_second.py takes p1 where the line enters the shirt (shoulder) and p2
# where it leaves (hem). The executive looks this file up as "2s-<garment>" before the authors' "2s" (real shirt).
name: 2s-tshirt
template:
  garment: tshirt
units: garment_m
alternatives:
  - name: right-side
    lines:
      - [[0.11, 0.35], [0.11, -0.30]]
