# expect: IsOutcome 'IsOutcome' is missing required input port 'outcomes'
root:
  type: Sequence
  memory: true
  children:
    - {type: RunPrimitive, primitive: home, result: "{result}"}
    - {type: IsOutcome, result: "{result}"}
