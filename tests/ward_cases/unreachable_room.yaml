map: closed_map.yaml
robot: { radius_m: 0.2, dock: dock }
locations:
  dock: { pose: [1.0, 1.25, 0.0], kind: dock }
  locked_room: { pose: [3.0, 1.25, 0.0] }
