mission: indent
tree:
  sequence:
    - navigate: { to: or_3 }
    - log: picking
     - pick: {}
