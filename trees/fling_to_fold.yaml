tree: fling_to_fold
doc: >
  The paper's fling-to-fold strategy. The policy is offered the fling-to-fold during smoothing (the image-only
  heuristic takes it as soon as the template placed on the shirt shows a sleeve and the bottom corner on its side);
  smoothing stops once one was executed, and the shirt, which it landed with that side folded over (the
  instruction's first line), is folded along the instruction's remaining lines, registered with the template
  folded along the first (LinesFoldedByFlingToFold counts it). Smoothed without one (Sufficiently Smoothed),
  every line is folded, as in the instruction fold.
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
      remap: {observation: observation, mask: mask, coverage: coverage, action: action, steps: steps, result: result}
      params: {horizon: $horizon, exit_after: fling_to_fold, offer: fling_to_fold}
    - {type: CountPrefoldedLines, name: LinesFoldedByFlingToFold, result: "{result}", primitives: fling_to_fold,
       lines: 1, prefolded: "{prefolded}"}
    - type: Include
      file: fold_lines.yaml
      name: Fold
      remap: {observation: observation, mask: mask, coverage: coverage, prefolded: prefolded}
      params: {instruction: $instruction, prefolded_lines: "{prefolded}", turn_before_fold: $turn_before_fold,
               side_move_before_fold: $side_move_before_fold, centre_before_fold: $centre_before_fold,
               long_fold_move: $long_fold_move}
