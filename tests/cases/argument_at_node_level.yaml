mission: argument_level
tree:
  sequence:
    - navigate:
      to: or_3
