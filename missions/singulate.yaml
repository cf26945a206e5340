# yaml-language-server: $schema=../schemas/mission.schema.json
# The dirty-side job: clear a tray, sorting every instrument into the bin for its kind.
mission: singulate
doc: Pick every instrument from the tray, top first, and sort it into the bin for its kind.
params:
  tray: { type: location, default: central_supply, doc: where the tray is }
  sort_to: { type: location, default: sorting, doc: where the bins are }
blackboard:
  sorted: 0
  seen: -1                        # what identify saw last (it writes `seen`; 0: an empty tray)
tree:
  sequence:
    - navigate: { to: $tray }
    - repeat:
        until: failure            # ends when identify finds nothing more to pick
        do:
          sequence:
            - retry:
                times: 3          # the next candidate if a pick fails twice
                do:
                  sequence:
                    - identify: {}
                    - pick: { attempts: 2 }
            - navigate: { to: $sort_to }
            - place: {}           # the bin for the instrument's kind
            - script: "sorted += 1"
            - navigate: { to: $tray }
    - fallback:                   # done only if the tray is really empty
        - condition: seen == 0
        - fail: "stopped with instruments still in the tray (identify saw {seen}); the trace says why"
    - log: "tray cleared: {sorted} instruments sorted"
    - dock: {}
