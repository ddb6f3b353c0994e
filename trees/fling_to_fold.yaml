tree: fling_to_fold
doc: >
  The paper's fling-to-fold strategy. Smoothing stops as soon as a fling-to-fold was executed (or when Sufficiently
  Smoothed); the remaining lines of the F2F instruction are then folded.
params:
  horizon: {default: 10, doc: "H"}
  instruction: {default: "", doc: "instruction for the lines after the F2F ('' = the episode's garment)"}
  side_move_before_fold: {default: false, doc: "move a side fold (both picks on one side of the body) toward the middle first (measured: helps from flat, not in towel episodes; docs/evaluation.md)"}
  turn_before_fold: {default: true, doc: "turn the garment across the robot before folding when it lies deeper in x than the fold reach (false: fold as it lies)"}
  centre_before_fold: {default: false, doc: "bring the garment's centre to y = 0 before folding (with the turn, or a y-only move when more than 3 cm off; measured: helps from flat, not in towel episodes; docs/evaluation.md)"}
  long_fold_move: {default: true, doc: "before a long fold (its line across the robot) that does not fit the arms' long reach band where it lies (the t-shirt's half), move the garment along x to put the line at x 0.375 m, the band's middle (docs/skills.md)"}
root:
  type: Sequence
  name: FlingToFold
  memory: true
  children:
    - type: Include
      file: smooth.yaml
      name: Smooth
      remap: {observation: observation, mask: mask, coverage: coverage, action: action, steps: steps}
      params: {horizon: $horizon, exit_after: fling_to_fold}
    - type: Include
      file: fold_lines.yaml
      name: Fold
      remap: {observation: observation, mask: mask, coverage: coverage}
      params: {instruction: $instruction, turn_before_fold: $turn_before_fold,
               side_move_before_fold: $side_move_before_fold, centre_before_fold: $centre_before_fold,
               long_fold_move: $long_fold_move}
