map: maps/nope.yaml
locations:
  dock: { pose: [1.75, 2.75, 0.0], kind: dock }
