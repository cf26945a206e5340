# yaml-language-server: $schema=../schemas/mission.schema.json
# The dirty-side job: clear a tray, sorting every instrument into the bin for its kind and
# setting aside, for a person to look at, every one whose code cannot be read.
mission: singulate
doc: Pick every instrument from the tray, top first; sort each into the bin for its kind, and put one that cannot be sorted in the exception bin with the reason.
params:
  tray: { type: location, default: central_supply, doc: where the tray is }
  sort_to: { type: location, default: sorting, doc: where the bins are }
  exceptions: { type: location, default: exceptions, doc: the exception bin (what cannot be sorted) }
blackboard:
  sorted: 0
  aside: 0
  seen: -1                        # what identify saw last (it writes `seen`; 0: an empty tray)
tree:
  sequence:
    - navigate: { to: $tray }
    - repeat:
        until: failure            # ends when identify finds nothing more to pick
        do:
          sequence:
            - navigate: { to: $tray }   # every look starts at the tray (at once when there)
            - retry:
                times: 3          # the next candidate if a pick fails twice
                do:
                  sequence:
                    - identify: { unknown: true }   # no readable code: set it aside
                    - pick: { attempts: 2 }
            - fallback:
                - sequence:       # known: the bin for its kind
                    - condition: held != "unknown"
                    - navigate: { to: $sort_to }
                    - place: {}
                    - script: "sorted += 1"
                - sequence:       # unknown, or it would not leave the magnet over its bin
                    - navigate: { to: $exceptions }
                    - set_aside: {}
                    - script: "aside += 1"
    - fallback:                   # done only if the tray is really empty
        - condition: seen == 0
        - fail: "stopped with instruments still in the tray (identify saw {seen}); the trace says why"
    - log: "tray cleared: {sorted} sorted, {aside} set aside"
    - dock: {}
