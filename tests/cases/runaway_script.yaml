mission: runaway
blackboard: { count: 0 }
tree:
  sequence:
    - script: |
        loop {
          count += 1;
        }
