# yaml-language-server: $schema=../schemas/scenario.schema.json
# The arm is out of calibration: the gripper lands 12 mm further forward and 8 mm further right
# than it reports. Picks at the tray camera's coordinates land off the pick point; aligning with
# the gripper camera (missions/fetch_aligned.yaml) corrects it.
scenario: arm_offset
arm_offset: [0.012, -0.008]
