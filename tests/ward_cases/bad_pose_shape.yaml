map: ../../maps/ward.yaml
robot: { radius_m: 0.25, dock: dock }
locations:
  dock: { pose: [1.75, 2.75], kind: dock }
