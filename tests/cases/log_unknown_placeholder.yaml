mission: placeholders
params: { battery: 0.9 }
tree:
  log: "battery at {batery}"
