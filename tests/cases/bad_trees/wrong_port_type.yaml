# expect: port 'horizon' of CountStep expects int, got str 'ten'
root:
  type: CountStep
  horizon: ten
  steps: "{steps}"
