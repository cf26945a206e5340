map: ../../maps/ward.yaml
robot: { radius_m: -1, dock: dock }
locations:
  dock: { pose: [1.75, 2.75, 0.0], kind: dock }
