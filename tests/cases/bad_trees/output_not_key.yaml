# expect: output port 'observation' of CaptureObservation must be wired to a \{key\}
root:
  type: CaptureObservation
  observation: obs
