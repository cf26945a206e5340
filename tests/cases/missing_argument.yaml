mission: missing
tree:
  sequence:
    - navigate: or_3
    - deliver: {}
