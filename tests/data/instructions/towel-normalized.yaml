# The authors' towel instruction (alternative 0 of towel.json) with normalised coordinates (0..1 of 1032 x 772).
template:
  mask: ../speedfolding/towel-template.png
  frame: full
units: normalized
alternatives:
  - lines:
      - [[0.5, 0.97150259], [0.5, 0.06476684]]
      - [[0.17441860, 0.5], [0.85271318, 0.5]]
