mission: sub_missing
tree:
  sequence:
    - subtree: { file: helpers/no_such_mission.yaml }
