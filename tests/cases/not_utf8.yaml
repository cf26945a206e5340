mission: café
tree:
  dock: {}
