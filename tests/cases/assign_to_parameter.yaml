mission: constant
params: { attempts: 2 }
tree:
  script: "attempts = 5"
