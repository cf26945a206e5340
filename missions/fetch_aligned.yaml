# yaml-language-server: $schema=../schemas/mission.schema.json
# Fetch one instrument, servoing the gripper camera onto it before each pick: the pick point
# the tray camera gave is corrected where the gripper camera sees the instrument's code (an arm
# out of calibration still picks true; try --scenario scenarios/arm_offset.yaml).
mission: fetch_aligned
doc: Fetch an instrument that lies free, aligning the gripper on it by visual servoing before picking, and deliver it.
params:
  item: { type: item, default: forceps-adson, doc: the instrument to fetch }
  from: { type: location, default: central_supply, doc: where its tray is }
  to: { type: location, default: or_3, doc: where it goes }
tree:
  sequence:
    - navigate: { to: $from }
    - retry:
        times: 3
        do:
          sequence:
            - identify: { item: $item }
            - align: {}
            - pick: { attempts: 1 }
    - navigate: { to: $to }
    - deliver: { at: $to }
