mission: runtime
blackboard: { count: 0 }
tree:
  sequence:
    - script: "count += 1"
    - script: "count = 10 / (count - 1)"
