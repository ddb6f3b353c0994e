# expect: argument 'policy' of Parallel is 'all'.*valid: success_on_all, success_on_one
root:
  type: Parallel
  policy: all
  children:
    - {type: CaptureObservation, observation: "{obs}"}
