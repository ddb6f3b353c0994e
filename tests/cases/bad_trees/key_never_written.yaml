# expect: reads blackboard key /observation .*nothing writes it
root:
  type: Sequence
  memory: true
  children:
    - {type: SegmentGarment, observation: "{observation}", mask: "{mask}", coverage: "{coverage}"}
