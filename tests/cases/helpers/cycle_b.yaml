mission: cycle_b
tree:
  sequence:
    - log: in b
    - subtree: { file: cycle_a.yaml }
