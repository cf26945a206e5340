mission: bare
tree:
  sequence:
    - dock
    - release: {}
