# Trays are at source locations: an identify after driving to a destination finds none.
mission: no_tray
tree:
  sequence:
    - navigate: { to: or_1 }
    - identify: {}
