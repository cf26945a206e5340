mission: empty
tree:
  sequence: []
