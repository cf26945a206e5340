# yaml-language-server: $schema=../schemas/mission.schema.json
# Look at a source tray and report what lies on top: the instrument identify would hand to
# pick, with its pick point. A dry run shows what the camera sees before a real fetch.
mission: inspect
doc: Drive to a tray, identify an instrument nothing lies on, log it, and go back to the dock.
params:
  at: { type: location, default: central_supply, doc: the tray to look at }
  item: { type: text, default: "", doc: "the instrument wanted (empty: any on top)" }
tree:
  sequence:
    - navigate: { to: $at }
    - identify: { item: $item }
    - log: "on top: {target}"
    - dock: {}
