params: { item: forceps }
tree:
  dock: {}
