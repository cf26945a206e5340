mission: refs
params: { item: scissors-mayo, from: central_supply }
tree:
  sequence:
    - navigate: { to: $from }
    - identify: { item: $itme }
