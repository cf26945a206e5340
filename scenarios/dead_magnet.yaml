# yaml-language-server: $schema=../schemas/scenario.schema.json
# The electromagnet holds nothing: every pick fails, and the mission must end cleanly with the
# reason and the robot safe.
scenario: dead_magnet
faults: { slip: 1.0 }
