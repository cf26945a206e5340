# yaml-language-server: $schema=../schemas/scenario.schema.json
# The Mayo scissors lie under DeBakey forceps in the central supply tray: asking for them names
# what lies on them; asking for anything gets an instrument nothing lies on.
scenario: buried_scissors
trays:
  central_supply:
    - { id: scissors-mayo, side: front, at: [800, 600, 0.0], z: 1 }
    - { id: forceps-debakey, side: front, at: [930, 650, -1.5708], z: 2 }
    - { id: scalpel-handle-3, side: back, at: [400, 300, 0.3], z: 1 }
