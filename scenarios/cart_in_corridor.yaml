# yaml-language-server: $schema=../schemas/scenario.schema.json
# A cart left in the main corridor, on the way from the dock to the operating rooms.
scenario: cart_in_corridor
start: dock
obstacles:
  - { name: cart, circle: [8.0, 6.5, 0.35] }
