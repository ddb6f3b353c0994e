# expect: port 'primitive' of RunPrimitive: 'flip' not allowed.*valid: fling
root:
  type: RunPrimitive
  primitive: flip
  result: "{result}"
