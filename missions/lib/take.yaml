# yaml-language-server: $schema=../../schemas/mission.schema.json
# errand's standard library (`subtree: { file: "errand:take", ... }` from any mission): take one
# instrument from a tray, digging it out of the pile. Shipped inside errand; this file is what
# it holds.
mission: take
doc: Takes an instrument from the tray at `from` (the `item` named, or any of a `kind`), digging it out when it is buried (what lies on it, or an unreadable one touching it, is set aside at `aside`); every look starts at the tray, a pick given up moves on. Ends holding it, its load cell checked.
params:
  from: { type: location, doc: where the tray is }
  item: { type: string, default: "", doc: "the instrument wanted (empty: any of `kind`)" }
  kind: { type: string, default: "", doc: "any instrument of this kind (when `item` is empty)" }
  aside: { type: location, default: staging, doc: where instruments lying on it are set aside }
tree:
  retry:
    times: 30                             # look again after each instrument set aside (#34: 16
                                          # ran out on trays dug out to the last instrument)
    do:
      sequence:
        - navigate: { to: $from }         # every look starts at the tray (at once when there)
        - fallback:
            - sequence:                   # free: take it
                # The one wanted, also by shape when its code cannot be read: a fit of 0.6
                # is enough here, because pick weighs it and looks at it under the magnet before
                # it is kept (0.85 left it unknown, and it was set aside with the pile: #34).
                - identify: { item: $item, kind: $kind, min_confidence: 0.6 }
                - pick: { attempts: 2 }   # the same instrument twice, then look again
            - force_failure:              # buried: set aside one lying on it, then look again
                sequence:
                  - identify: { on: $item, on_kind: $kind, unknown: true }
                  - pick: { attempts: 2 }
                  - navigate: { to: $aside }
                  - place: { releases: 8 }   # stuck: stronger, with a shake, up to 8 times
