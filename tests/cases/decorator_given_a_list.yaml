mission: do_list
tree:
  retry:
    times: 2
    do:
      - identify: {}
      - pick: {}
