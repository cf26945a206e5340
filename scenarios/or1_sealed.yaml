# yaml-language-server: $schema=../schemas/scenario.schema.json
# OR 1's only door is blocked for good: a mission going there must fail, with the reason.
scenario: or1_sealed
start: dock
obstacles:
  - { name: "OR 1's door", rect: [2.5, 7.45, 4.0, 8.05] }
