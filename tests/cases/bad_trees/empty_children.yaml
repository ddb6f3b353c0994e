# expect: Selector 'Fallbacks' needs a non-empty 'children:' list
root:
  type: Selector
  name: Fallbacks
  memory: false
  children: []
