# yaml-language-server: $schema=../../schemas/mission.schema.json
# errand's standard library (`subtree: { file: "errand:clear_tray", ... }` from any mission):
# clear a tray into bins, setting aside what cannot be sorted. Shipped inside errand; this file
# is what it holds.
mission: clear_tray
doc: Clears the tray at `tray`, top first, each instrument into the bin for its kind at `sort_to`; one whose code cannot be read, or that will not go into its bin, into the exception bin at `exceptions` with the reason. Succeeds only when the tray is empty.
params:
  tray: { type: location, doc: where the tray is }
  sort_to: { type: location, default: sorting, doc: where the bins are }
  exceptions: { type: location, default: exceptions, doc: the exception bin (what cannot be sorted) }
blackboard:
  sorted: 0
  aside: 0
  seen: -1                        # what identify saw last (it writes `seen`; 0: an empty tray)
tree:
  sequence:
    - repeat:
        until: failure            # ends when identify finds nothing more to pick
        do:
          sequence:
            - navigate: { to: $tray }   # every look starts at the tray (at once when there)
            - retry:
                times: 6          # the next candidate if a pick fails twice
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
                - sequence:       # no readable code
                    - condition: held == "unknown"
                    - navigate: { to: $exceptions }
                    - set_aside: {}
                    - script: "aside += 1"
                - sequence:       # it could not be put in its bin (stuck to the magnet, say)
                    - navigate: { to: $exceptions }
                    - set_aside: { reason: "could not be put in its bin: the trace says why", releases: 8 }
                    - script: "aside += 1"
    - fallback:                   # done only if the tray is really empty
        - condition: seen == 0
        - fail: "stopped with instruments still in the tray (identify saw {seen}); the trace says why"
    - log: "tray cleared: {sorted} sorted, {aside} set aside"
