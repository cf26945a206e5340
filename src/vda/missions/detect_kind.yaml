mission: vda_detect
params:
  kind: { type: string }
tree:
  identify: { kind: $kind }
