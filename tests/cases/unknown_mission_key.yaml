mission: keys
paramz: { item: forceps }
tree:
  dock: {}
