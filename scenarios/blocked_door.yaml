# yaml-language-server: $schema=../schemas/scenario.schema.json
# The corridor door of OR 3 is blocked: the robot must go round through the sterile store.
scenario: blocked_door
start: dock
obstacles:
  - { name: "OR 3's corridor door", rect: [14.5, 7.45, 16.0, 8.05] }
