mission: typo
tree:
  sequence:
    - navgate: { to: or_3 }
