# expect: unknown param \$horizn.*valid: horizon
params:
  horizon: 10
root:
  type: CountStep
  horizon: $horizn
  steps: "{steps}"
