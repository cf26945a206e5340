mission: repeat_both
tree:
  repeat:
    times: 3
    until: failure
    do: { dock: {} }
