# expect: unknown node type 'CaptureImage'.*valid: .*CaptureObservation
root:
  type: Sequence
  memory: true
  children:
    - {type: CaptureImage, observation: "{obs}"}
