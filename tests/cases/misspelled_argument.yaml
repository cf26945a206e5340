mission: typo
tree:
  sequence:
    - navigate: { too: or_3 }
