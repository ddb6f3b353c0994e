# The authors' shirt instruction (shirt.json) in our YAML format. Coordinates: template pixels of the full
# 1032x772 camera frame. A line runs start -> end; the part LEFT of the travel direction (on screen) is lifted and
# laid over the other part (the base).
name: shirt
template:
  mask: ../speedfolding/shirt-template.png
  frame: full
units: px
alternatives:
  - name: left-sleeve-first
    lines:
      - [[380, 757], [380, 57]]     # left sleeve + body side onto the middle
      - [[629, 57], [629, 757]]     # right sleeve + body side onto the middle
      - [[107, 394], [907, 394]]    # collar half down onto the hem half
    grasp_points: [[417, 394], [592, 394]]
  - name: right-sleeve-first
    lines:
      - {start: [629, 57], end: [629, 757]}
      - {start: [380, 757], end: [380, 57]}
      - {start: [107, 394], end: [907, 394]}
    grasp_points: [[417, 394], [592, 394]]
