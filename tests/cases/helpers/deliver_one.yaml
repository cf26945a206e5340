mission: deliver_one
params:
  item: { type: item }
  to: { type: location, default: or_1 }
tree:
  sequence:
    - identify: { item: $item }
    - pick: {}
    - navigate: { to: $to }
    - deliver: { at: $to }
