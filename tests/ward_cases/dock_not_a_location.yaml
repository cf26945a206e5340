map: ../../maps/ward.yaml
robot: { radius_m: 0.25, dock: dok }
locations:
  dock: { pose: [1.75, 2.75, 0.0], kind: dock }
