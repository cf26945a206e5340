# yaml-language-server: $schema=../schemas/faults.schema.json
# The everyday ward (default.yaml) with a magnet that takes the instrument beside the one under
# it one pick in five: for measuring what the pick's checks (load cell, gripper camera) catch
# (BENCHMARKS.md "What the magnet holds").
faults: magnet
slip: [0, 0.25]
stick: [0, 0.05]
neighbour: 0.2
smudge: [0, 0.1]
lighting_gain: [0.7, 1.3]
sonar_dropout: [0, 0.05]
sonar_ghost: [0, 0.01]
wheel_slip: [0.001, 0.01]
heading_drift: [0.0001, 0.001]
arm_offset_m: [0, 0.008]
blocked_corridor: { chance: 0.2, from_s: [0, 300], for_s: [30, 240] }
person_crossing: { chance: 0.5, from_s: [0, 200], speed: [0.4, 1.4] }
