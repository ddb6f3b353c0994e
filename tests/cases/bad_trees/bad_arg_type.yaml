# expect: argument 'num_failures' of Retry must be int, got 2.5
root:
  type: Retry
  num_failures: 2.5
  child: {type: CaptureObservation, observation: "{obs}"}
