# expect: duplicate key 'memory'.*first at line 4
root:
  type: Sequence
  memory: true
  memory: false
  children:
    - {type: CaptureObservation, observation: "{obs}"}
