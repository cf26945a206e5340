mission: parallel
tree:
  parallel:
    success: 3
    do:
      - dock: {}
      - log: hello
