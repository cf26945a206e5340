map: ../../maps/ward.yaml
robot: { radius_m: 0.25, dock: dock }
locations:
  dock: { pose: [1.75, 2.75, 0.0], kind: dock }
  far_away: { pose: [30.0, 5.0, 0.0] }
