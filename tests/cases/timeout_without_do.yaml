mission: timeout
tree:
  timeout: { after: 30s }
