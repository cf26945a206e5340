mission: vda_drop
params:
  to: { type: location }
tree:
  deliver: { at: $to }
