# expect: leaf CaptureObservation takes no 'children'
root:
  type: CaptureObservation
  observation: "{obs}"
  children:
    - {type: CaptureObservation, observation: "{obs2}"}
