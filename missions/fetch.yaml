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
          fallback:
            - force_failure:              # buried: set aside one instrument lying on it
                sequence:
                  - identify: { on: $item }   # fails at once when nothing lies on it
                  - pick: { attempts: 2 }
                  - navigate: { to: $aside }
                  - place: {}
                  - navigate: { to: $from }
            - sequence:                   # free: take it
                - identify: { item: $item }
                - pick: { attempts: 2 }   # the same instrument twice, then look again
    - navigate: { to: $to }
    - deliver: { at: $to }
