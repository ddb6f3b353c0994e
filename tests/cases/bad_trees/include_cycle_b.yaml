# expect: include cycle: include_cycle_b.yaml -> include_cycle_a.yaml -> include_cycle_b.yaml
root:
  type: Sequence
  memory: true
  children:
    - {type: Include, file: include_cycle_a.yaml}
