# yaml-language-server: $schema=../schemas/mission.schema.json
# Fetch one instrument from a source tray and deliver it.
mission: fetch
doc: Fetch an instrument from a tray and deliver it to a destination's bin, digging it out of the pile when it is buried.
params:
  item: { type: item, default: scissors-mayo, doc: the instrument to fetch }
  from: { type: location, default: central_supply, doc: where its tray is }
  to: { type: location, default: or_3, doc: where it goes }
  aside: { type: location, default: staging, doc: where instruments lying on it are set aside }
tree:
  sequence:
    - navigate: { to: $from }
    - retry:
        times: 16                         # look again after each instrument set aside
        do:
          sequence:
            - navigate: { to: $from }     # every look starts at the tray (at once when there)
            - fallback:
                - sequence:               # free: take it
                    - identify: { item: $item }
                    - pick: { attempts: 2 }   # the same instrument twice, then look again
                - force_failure:          # buried: set aside one lying on it, then look again
                    sequence:
                      - identify: { on: $item, unknown: true }   # or an unreadable one touching it
                      - pick: { attempts: 2 }
                      - navigate: { to: $aside }
                      - place: {}
    - navigate: { to: $to }
    - deliver: { at: $to }
