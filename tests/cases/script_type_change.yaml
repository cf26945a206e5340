mission: types_at_run
blackboard: { count: 0 }
tree:
  script: count = "many"
