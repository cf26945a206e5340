# yaml-language-server: $schema=../schemas/faults.schema.json
# A bad day on the ward, harsher than default.yaml in every fault: a worn magnet face, dirty
# codes, a flickering lamp, a noisy sonar, slippery floors, an arm knocked out of calibration,
# a magnet that now and then takes the instrument beside the one under it, a corridor blocked
# in two runs in five, and someone crossing in most runs. For tuning missions
# and the engine against more than the everyday (BENCHMARKS.md "Success rates").
faults: harsh
slip: [0, 0.35]             # chance a pick that should hold slips off
stick: [0, 0.1]             # chance an instrument stays stuck after the waveform
neighbour: [0, 0.1]         # chance the magnet takes the instrument beside the one under it
smudge: [0, 0.2]            # chance a code is smudged past reading
lighting_gain: [0.55, 1.5]  # factor on the tray's light
sonar_dropout: [0, 0.1]     # chance a reading is missing
sonar_ghost: [0, 0.03]      # chance a reading is a ghost echo
wheel_slip: [0.002, 0.02]   # σ of each wheel's fixed slip
heading_drift: [0.0002, 0.002]
arm_offset_m: [0, 0.012]    # the arm's calibration error, metres
blocked_corridor: { chance: 0.4, from_s: [0, 300], for_s: [60, 300] }
person_crossing: { chance: 0.8, from_s: [0, 200], speed: [0.4, 1.6] }
