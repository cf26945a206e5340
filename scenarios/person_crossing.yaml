# yaml-language-server: $schema=../schemas/scenario.schema.json
# A person crosses the corridor in front of the robot, then leaves.
scenario: person_crossing
start: dock
obstacles:
  - { name: person, circle: [6.0, 5.8, 0.25], move_to: [6.0, 7.2], speed: 0.2, from_s: 8, until_s: 30 }
