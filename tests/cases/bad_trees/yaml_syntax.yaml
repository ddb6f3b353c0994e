# expect: YAML syntax error
root:
  type: Sequence
  memory: true
  children: [ {type: CaptureObservation, observation: "{obs}"}
