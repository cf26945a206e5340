# yaml-language-server: $schema=../schemas/mission.schema.json
# Fetch one instrument, servoing the gripper camera onto its code before the pick: the pick
# point the tray camera gave is corrected where the gripper camera sees the instrument's code
# (an arm out of calibration still picks true; try --scenario scenarios/arm_offset.yaml).
# Buried, it is dug out as `fetch` does.
mission: fetch_aligned
doc: Fetch an instrument, aligning the gripper on its code by visual servoing before picking it, digging it out of the pile when it is buried, and deliver it.
params:
  item: { type: item, default: forceps-adson, doc: the instrument to fetch }
  from: { type: location, default: central_supply, doc: where its tray is }
  to: { type: location, default: or_3, doc: where it goes }
  aside: { type: location, default: staging, doc: where instruments lying on it are set aside }
tree:
  sequence:
    - navigate: { to: $from }
    - retry:
        times: 16                         # look again after each instrument set aside
        do:
          sequence:
            - navigate: { to: $from }     # every look starts at the tray (at once when there)
            - fallback:
                - sequence:               # free: align on its code, take it
                    - identify: { item: $item }
                    - fallback:
                        - align: {}
                        - identify: { item: $item }   # its code lost from above: as seen
                    - pick: { attempts: 2 }
                - force_failure:          # buried: set aside one lying on it, then look again
                    sequence:
                      - identify: { on: $item, unknown: true }
                      - pick: { attempts: 2 }
                      - navigate: { to: $aside }
                      - place: { releases: 8 }
    - navigate: { to: $to }
    - deliver: { at: $to, releases: 6 }
