mission: dup
tree:
  navigate: { to: or_3 }
tree:
  dock: {}
