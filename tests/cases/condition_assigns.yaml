mission: assign
blackboard: { count: 0 }
tree:
  condition: "count = 1"
