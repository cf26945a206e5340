# yaml-language-server: $schema=schemas/locations.schema.json
# The demo ward's location library: its map, the instrument templates for its trays, the robot,
# and every place a mission may name. Poses are [x, y, theta] in map metres and radians.
map: maps/ward.yaml
templates: templates/
robot: { radius_m: 0.25, dock: dock }
locations:
  dock:           { pose: [1.75, 2.75, 1.5708], kind: dock }
  central_supply: { pose: [7.75, 2.75, -1.5708], kind: source }
  sorting:        { pose: [15.25, 2.75, 1.5708], kind: staging, bins: [scissors, forceps, needle_holder, scalpel, retractor, clamp] }
  staging:        { pose: [21.25, 2.75, 0.0], kind: staging }
  exceptions:     { pose: [11.75, 2.75, 1.5708], kind: exceptions }   # for a person to look at
  or_1:           { pose: [3.25, 9.75, 1.5708], kind: destination, bins: [scissors, forceps, clamp] }
  or_2:           { pose: [9.25, 9.75, 1.5708], kind: destination, bins: [scissors, forceps, clamp] }
  or_3:           { pose: [15.25, 9.75, 1.5708], kind: destination, bins: [scissors, forceps, clamp] }
  sterile_store:  { pose: [21.25, 9.75, 1.5708], kind: source }
  corridor_west:  { pose: [1.75, 6.5, 0.0], kind: waypoint }
  corridor_east:  { pose: [22.75, 6.5, 3.1416], kind: waypoint }
