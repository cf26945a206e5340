mission: unknown_var
params: { battery: 0.8 }
tree:
  sequence:
    - condition: battery > 0.2 && batery < 1.0
    - dock: {}
