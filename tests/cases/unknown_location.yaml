mission: typo_place
params:
  to: { type: location, default: or_9 }
  via: corridor_wst
tree:
  sequence:
    - navigate: or3
    - navigate: $via
    - navigate: { to: $to }
