mission: bad_pose
tree:
  sequence:
    - navigate: { to: [12.0, 6.5, 0.0] }
    - navigate: { to: [0.1, 0.1, 0.0] }
