# What the BehaviorTree.CPP tutorials' and examples' own nodes are in errand, for
# `errand import btcpp --map btcpp-tutorials TREE.xml` (built into errand). The tutorials' C++
# nodes are stand-ins that print a line and succeed; here the ones that say something become
# `log`, the ones that move the robot become errand's actions, and the rest succeed, each with
# its `why` beside it in the mission. A map for a robot of your own names its real actions.
map: btcpp-tutorials
enums: { RED: 1, BLUE: 2, GREEN: 3, THE_ANSWER: 42 }
nodes:
  SaySomething: { as: log, ports: { message: message } }
  SaySomething2: { as: log, ports: { message: message } }
  SayRuntimePort: { as: log, ports: { message: message } }
  SayHello: { as: log, args: { message: "Hello" } }
  SayHi: { as: log, args: { message: "Hi" }, ignore: [animal] }
  SayStuff: { as: log, args: { message: "stuff" } }
  PrintTarget: { as: log, ports: { target: message } }
  PrintNumber: { as: log, ports: { value: message, val: message } }
  PrintVector: { as: log, ports: { value: message } }
  ThinkWhatToSay: { as: succeed, outputs: [text], why: "the tutorial's node thinks of a text" }
  ThinkRuntimePort: { as: succeed, outputs: [text], why: "the tutorial's node thinks of a text" }
  CalculateGoal: { as: succeed, outputs: [goal], why: "the tutorial's node computes a goal" }
  MoveBase: { as: navigate, ports: { goal: { to: to, unit: pose } } }
  MoveTo: { as: navigate, ports: { goal: { to: to, unit: pose } } }
  ApproachObject: { as: succeed, why: "the tutorial's stand-in" }
  CheckBattery: { as: condition, args: { if: "true" }, why: "the tutorial's stand-in" }
  BatteryOK: { as: condition, args: { if: "true" }, why: "the tutorial's stand-in" }
  CheckTemperature: { as: condition, args: { if: "true" }, why: "the tutorial's stand-in" }
  CheckStatus: { as: condition, args: { if: "true" }, why: "the tutorial's stand-in" }
  OpenGripper: { as: release }
  CloseGripper: { as: succeed, why: "errand's gripper is a magnet: `pick` closes it on what it picks" }
  IsDoorClosed: { as: condition, args: { if: "true" }, why: "the tutorial's stand-in" }
  OpenDoor: { as: succeed, why: "the tutorial's stand-in" }
  PassThroughDoor: { as: succeed, why: "the tutorial's stand-in" }
  PickLock: { as: succeed, why: "the tutorial's stand-in" }
  SmashDoor: { as: succeed, why: "the tutorial's stand-in" }
  Action_A: { as: succeed, why: "the tutorial's stand-in" }
  Action_B: { as: succeed, why: "the tutorial's stand-in" }
  CreateCat: { as: succeed, outputs: [animal], why: "the tutorial's stand-in" }
  CreateSphynx: { as: succeed, outputs: [animal], why: "the tutorial's stand-in" }
  NodeWithDefaultPoints: { as: succeed, ignore: [input, pointA, pointB, pointC, pointD, pointE, pointF], why: "the tutorial's stand-in" }
  SetTask: { as: succeed, outputs: [task], ignore: [type], why: "the tutorial's stand-in" }
  GenerateWaypoints: { as: succeed, outputs: [waypoints], why: "the tutorial's stand-in" }
  UseWaypoint: { as: log, ports: { waypoint: message } }
  PushIntoVector: { as: succeed, ignore: [value], outputs: [vector], why: "the tutorial's stand-in" }
  UpdatePosition: { as: succeed, outputs: [pos, vec_double, vec_string, waypoints], why: "the tutorial's stand-in" }
