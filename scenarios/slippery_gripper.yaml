# yaml-language-server: $schema=../schemas/scenario.schema.json
# A worn magnet face: half the picks that should hold slip off. Picks retry the same instrument,
# then identify moves on to the next candidate.
scenario: slippery_gripper
faults: { slip: 0.5 }
