mission: cycle_top
tree:
  sequence:
    - subtree: helpers/cycle_a.yaml
