mission: defaults
params:
  attempts: { type: int, default: two }
tree:
  dock: {}
