mission: vda_pick
params:
  item: { type: item }
  from: { type: location }
  aside: { type: location }
tree:
  retry:
    times: 16
    do:
      fallback:
        - force_failure:
            sequence:
              - identify: { on: $item }
              - pick: { attempts: 2 }
              - navigate: { to: $aside }
              - place: {}
              - navigate: { to: $from }
        - sequence:
            - identify: { item: $item }
            - pick: { attempts: 2 }
