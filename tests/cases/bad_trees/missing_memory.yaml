# expect: Sequence 'Observe' needs argument 'memory'.*say true or false
root:
  type: Sequence
  name: Observe
  children:
    - {type: CaptureObservation, observation: "{obs}"}
