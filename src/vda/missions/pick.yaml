mission: vda_pick
params:
  item: { type: item }
  from: { type: location }
tree:
  retry:
    times: 2
    do:
      sequence:
        - identify: { item: $item }
        - pick: { attempts: 2 }
