# expect: unknown param 'horizn' for smooth.yaml.*valid: horizon
root:
  type: Include
  file: ../../../trees/smooth.yaml
  params: {horizn: 5}
