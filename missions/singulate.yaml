# yaml-language-server: $schema=../schemas/mission.schema.json
# The dirty-side job: clear a tray, sorting every instrument into the bin for its kind and
# setting aside, for a person to look at, every one whose code cannot be read.
mission: singulate
doc: Pick every instrument from the tray, top first; sort each into the bin for its kind, and put one that cannot be sorted in the exception bin with the reason.
params:
  tray: { type: location, default: central_supply, doc: where the tray is }
  sort_to: { type: location, default: sorting, doc: where the bins are }
  exceptions: { type: location, default: exceptions, doc: the exception bin (what cannot be sorted) }
tree:
  sequence:
    - navigate: { to: $tray }
    # errand's library (missions/lib/clear_tray.yaml): fails unless the tray ends empty.
    - subtree:
        file: "errand:clear_tray"
        params: { tray: $tray, sort_to: $sort_to, exceptions: $exceptions }
    - dock: {}
