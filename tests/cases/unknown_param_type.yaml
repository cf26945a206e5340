mission: types
params:
  attempts: { type: integr, default: 2 }
tree:
  dock: {}
