mission: retry_fraction
tree:
  retry:
    times: 2.5
    do:
      pick: {}
