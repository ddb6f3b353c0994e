tree: instruction_fold
doc: The paper's instruction fold. Smooth until Sufficiently Smoothed (or fail at the horizon), then fold the lines.
params:
  horizon: {default: 10, doc: "H"}
  instruction: {default: "", doc: "fold instruction ('' = the episode's garment)"}
root:
  type: Sequence
  name: InstructionFold
  memory: true
  children:
    - type: Include
      file: smooth.yaml
      name: Smooth
      remap: {observation: observation, mask: mask, coverage: coverage, action: action, steps: steps}
      params: {horizon: $horizon}
    - type: Include
      file: fold_lines.yaml
      name: Fold
      remap: {observation: observation, mask: mask, coverage: coverage}
      params: {instruction: $instruction}
