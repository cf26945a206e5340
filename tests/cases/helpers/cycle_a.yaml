mission: cycle_a
tree:
  subtree: cycle_b.yaml
