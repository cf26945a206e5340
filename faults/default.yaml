# yaml-language-server: $schema=../schemas/faults.schema.json
# A robot in everyday hospital use: a worn magnet face now and then, some dirt on the codes,
# lamps that vary, sonars that miss an echo, a corridor blocked for a while in one run in five,
# and people crossing. Each run draws its own value from every [low, high].
faults: default
slip: [0, 0.25]             # chance a pick that should hold slips off
stick: [0, 0.05]            # chance an instrument stays stuck after the waveform
smudge: [0, 0.1]            # chance a code is smudged past reading
lighting_gain: [0.7, 1.3]   # factor on the tray's light
sonar_dropout: [0, 0.05]    # chance a reading is missing
sonar_ghost: [0, 0.01]      # chance a reading is a ghost echo
wheel_slip: [0.001, 0.01]   # σ of each wheel's fixed slip
heading_drift: [0.0001, 0.001]
arm_offset_m: [0, 0.008]    # the arm's calibration error, metres
blocked_corridor: { chance: 0.2, from_s: [0, 300], for_s: [30, 240] }
person_crossing: { chance: 0.5, from_s: [0, 200], speed: [0.4, 1.4] }
