# yaml-language-server: $schema=../schemas/mission.schema.json
# Visit the operating rooms in turn and come back to the dock.
mission: patrol
doc: A round of the ward's operating rooms, pausing at each, then back to the dock.
params:
  pause: { type: duration, default: 10s, doc: how long to stay at each stop }
tree:
  sequence:
    - log: "patrol starts"
    - navigate: { to: or_1 }
    - wait: $pause
    - navigate: { to: or_2 }
    - wait: $pause
    - navigate: { to: or_3 }
    - wait: $pause
    - dock: {}
    - log: "patrol done"
