# The dirty-side job: clear a tray, sorting every instrument into the bin for its kind.
mission: singulate
doc: Pick every instrument from the tray, top first, and sort it into the bin for its kind.
params:
  tray: { type: location, default: central_supply, doc: where the tray is }
  sort_to: { type: location, default: sorting, doc: where the bins are }
blackboard:
  sorted: 0
tree:
  sequence:
    - navigate: { to: $tray }
    - repeat:
        until: failure            # identify fails when the tray is empty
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
    - log: "tray cleared: {sorted} instruments sorted"
