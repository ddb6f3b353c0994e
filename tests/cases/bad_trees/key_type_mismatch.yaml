# expect: port 'observation' of 'Segment' expects Observation but /coverage is written as float
root:
  type: Sequence
  memory: true
  children:
    - {type: CaptureObservation, observation: "{observation}"}
    - {type: SegmentGarment, name: First, observation: "{observation}", mask: "{mask}", coverage: "{coverage}"}
    - {type: SegmentGarment, name: Segment, observation: "{coverage}", mask: "{mask}", coverage: "{coverage2}"}
