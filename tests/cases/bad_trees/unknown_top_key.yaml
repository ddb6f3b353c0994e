# expect: unknown top-level key 'parameters'.*valid: tree, doc, params, blackboard, root
parameters: {horizon: 10}
root: {type: CaptureObservation, observation: "{obs}"}
