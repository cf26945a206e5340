mission: durations
tree:
  sequence:
    - wait: 5 parsecs
    - timeout:
        after: -3
        do: { dock: {} }
