# Fetch one instrument from a source tray and deliver it.
mission: fetch
doc: Fetch an instrument from a tray and deliver it to a destination's bin.
params:
  item: { type: item, default: scissors-mayo, doc: the instrument to fetch }
  from: { type: location, default: central_supply, doc: where its tray is }
  to: { type: location, default: or_3, doc: where it goes }
tree:
  sequence:
    - navigate: { to: $from }
    - retry:
        times: 3                        # up to three candidates from the pile
        do:
          sequence:
            - identify: { item: $item }   # best non-occluded candidate -> blackboard `target`
            - pick: { attempts: 2 }       # same instrument twice, then identify moves on
    - navigate: { to: $to }
    - deliver: { at: $to }
