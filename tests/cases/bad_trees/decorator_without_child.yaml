# expect: decorator Retry 'Retry' needs exactly one 'child:' node
root:
  type: Retry
  num_failures: 3
  children:
    - {type: CaptureObservation, observation: "{obs}"}
