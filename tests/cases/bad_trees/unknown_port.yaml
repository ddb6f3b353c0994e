# expect: unknown port 'image' for CaptureObservation.*valid ports: observation
root:
  type: CaptureObservation
  image: "{obs}"
