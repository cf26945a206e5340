mission: retry_zero
tree:
  retry:
    times: 0
    do:
      pick: {}
