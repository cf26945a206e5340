mission: syntax
params: { battery: 0.8 }
tree:
  sequence:
    - condition: "battery > (0.2 +"
    - dock: {}
