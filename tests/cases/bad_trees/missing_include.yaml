# expect: tree file not found: .*no_such_subtree.yaml
root:
  type: Sequence
  memory: true
  children:
    - {type: Include, file: no_such_subtree.yaml}
