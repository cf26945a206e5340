map: ../../maps/ward.yaml
robot: { radius_m: 0.25, dock: dock }
lcoations:
  dock: { pose: [1.75, 2.75, 0.0], kind: dock }
