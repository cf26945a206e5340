mission: quotes
tree:
  log: "never closed
