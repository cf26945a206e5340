# A function Rhai and errand do not have is a check error, not a silently false condition at run time.
mission: unknown_function
params: { limit: { type: duration, default: 20min } }
blackboard: { laps: 0 }
tree:
  repeat:
    until: failure
    do:
      sequence:
        - condition: "now() < limit"
        - script: "laps += 1; print(to_strin(laps));"
