# expect: missing 'root:'
tree: nothing
params: {horizon: 10}
