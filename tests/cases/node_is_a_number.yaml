mission: number
tree:
  sequence:
    - dock: {}
    - 42
