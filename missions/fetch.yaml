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
    # errand's library (missions/lib/take.yaml): look, pick, dig out, retry; ends holding it.
    - subtree: { file: "errand:take", params: { item: $item, from: $from, aside: $aside } }
    - navigate: { to: $to }
    - deliver: { at: $to, releases: 6 }   # a stuck instrument: stronger, with a shake, up to 6 times
