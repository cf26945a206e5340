# What Nav2's behavior-tree nodes are in errand, for `errand import btcpp --map nav2 TREE.xml`
# (this file is built into errand; `--map maps/nav2.yaml` reads a copy you changed).
#
# errand's `navigate` plans (jump point search on the ward's grid), follows the path, stops for
# and replans around what the sonars see, and waits for a blocked way to clear: it is Nav2's
# ComputePathToPose, FollowPath, the costmaps and most of the replanning in one action. So the
# planning node becomes `navigate`, the nodes that only feed or tune Nav2's own planner and
# controller succeed without doing anything, and the checks that steer Nav2's replanning give
# the answer that holds for errand's navigate. Each mapped node's `why` is written beside it
# in the mission, so a technician reads what was approximated.
map: nav2
nodes:
  # Controls and decorators.
  PipelineSequence:
    as: reactive_sequence
    why: "ticks its children from the first each tick, as Nav2's pipeline does"
  RoundRobin:
    as: fallback
    why: "tries its children in order until one succeeds (Nav2 starts at the next one each time)"
  RecoveryNode: { as: recovery, ports: { number_of_retries: retries } }
  RateController: { as: pass, ignore: [hz], why: "errand's navigate replans itself" }
  DistanceController: { as: pass, ignore: [distance], why: "errand's navigate replans itself" }
  SpeedController:
    as: pass
    ignore: [min_rate, max_rate, min_speed, max_speed]
    why: "errand's navigate replans itself"
  GoalUpdater: { as: pass, ignore: [input_goal, output_goal], why: "errand's goals do not change during a run" }
  GoalUpdatedController: { as: pass, why: "errand's goals do not change during a run" }
  PathLongerOnApproach: { as: pass, ignore: [path, prox_len, length_factor], why: "errand plans the shortest path" }
  inverter: { as: invert }
  # Planning and following: errand's navigate.
  ComputePathToPose:
    as: navigate
    ports: { goal: to }
    ignore: [path, planner_id, start, error_code_id, error_msg]
  ComputeRoute:
    as: navigate
    ports: { goal: to }
    ignore: [route, path, use_poses, error_code_id, error_msg]
    why: "errand plans on the ward's grid, not a route graph"
  NavigateToPose:
    as: navigate
    ports: { goal: to }
    ignore: [error_code_id, error_msg]
  DockRobot: { as: dock, ignore: [dock_id, error_code_id, error_msg] }
  FollowPath:
    as: succeed
    ignore: [path, controller_id, goal_checker_id, progress_checker_id, path_handler_id, tracking_feedback, error_code_id, error_msg]
    why: "errand's navigate follows the path it plans"
  SmoothPath:
    as: succeed
    ignore: [unsmoothed_path, smoothed_path, smoother_id, error_code_id, error_msg]
    why: "errand's navigate smooths its own path"
  TruncatePath: { as: succeed, ignore: [distance, input_path, output_path], why: "errand's navigate keeps its own path" }
  TruncatePathLocal:
    as: succeed
    ignore: [distance_forward, distance_backward, input_path, output_path]
    why: "errand's navigate keeps its own path"
  ConcatenatePaths: { as: succeed, ignore: [input_path1, input_path2, output_path], why: "errand's navigate keeps its own path" }
  GetPoseFromPath: { as: succeed, ignore: [path, index, pose], why: "errand's navigate keeps its own path" }
  RemovePassedGoals:
    as: succeed
    ignore: [input_goals, output_goals, radius, input_waypoint_statuses, output_waypoint_statuses]
    why: "errand's navigate keeps its own goals"
  GetNextFewGoals: { as: succeed, ignore: [input_goals, num_goals, output_goals], why: "errand's navigate keeps its own goals" }
  AppendGoalPoseToGoals: { as: succeed, ignore: [goal_pose, input_goals, output_goals], why: "errand's navigate keeps its own goals" }
  ExtractRouteNodesAsGoals: { as: succeed, ignore: [route, goals], why: "errand plans on the ward's grid, not a route graph" }
  GetCurrentPose: { as: succeed, ignore: [current_pose], why: "errand's navigate starts from the dead-reckoned pose" }
  # Nav2's selectors choose among its plugins; errand has one planner and one controller.
  PlannerSelector: { as: succeed, ignore: [default_planner, selected_planner, topic_name], why: "errand has one planner" }
  ControllerSelector: { as: succeed, ignore: [default_controller, selected_controller, topic_name], why: "errand has one controller" }
  GoalCheckerSelector: { as: succeed, ignore: [default_goal_checker, selected_goal_checker, topic_name], why: "errand's navigate checks its own goal" }
  ProgressCheckerSelector:
    as: succeed
    ignore: [default_progress_checker, selected_progress_checker, topic_name]
    why: "errand's navigate checks its own progress (`wait:`)"
  PathHandlerSelector: { as: succeed, ignore: [default_path_handler, selected_path_handler, topic_name], why: "errand has one controller" }
  # Recoveries.
  ClearEntireCostmap:
    as: succeed
    ignore: [service_name]
    why: "errand keeps no costmap: it replans around what the sonars see now"
  Wait:
    as: wait
    ports: { wait_duration: { to: for, unit: s } }
    ignore: [error_code_id, error_msg]
  Spin: { as: succeed, ignore: [spin_dist, is_recovery, time_allowance, error_code_id, error_msg], why: "errand has no spin in place" }
  BackUp:
    as: succeed
    ignore: [backup_dist, backup_speed, time_allowance, error_code_id, error_msg]
    why: "errand drives only along paths it has planned; it does not back up blind"
  DriveOnHeading:
    as: succeed
    ignore: [dist_to_travel, speed, time_allowance, error_code_id, error_msg]
    why: "errand drives only along paths it has planned"
  UndockRobot: { as: succeed, ignore: [dock_type, error_code_id, error_msg], why: "errand's navigate leaves the dock itself" }
  CancelControl: { as: succeed, why: "errand stops the robot when a node is halted" }
  # Conditions: the answer that holds for errand's navigate.
  GoalUpdated: { as: condition, args: { if: "false" }, why: "errand's goals do not change during a run" }
  GlobalUpdatedGoal: { as: condition, args: { if: "false" }, why: "errand's goals do not change during a run" }
  WouldAPlannerRecoveryHelp: { as: condition, args: { if: "true" }, ignore: [error_code] }
  WouldAControllerRecoveryHelp: { as: condition, args: { if: "true" }, ignore: [error_code] }
  WouldARouteRecoveryHelp: { as: condition, args: { if: "true" }, ignore: [error_code] }
  ValidatePath: { as: condition, args: { if: "true" }, ignore: [path], why: "errand's navigate replans when its way is blocked" }
  IsPathValid: { as: condition, args: { if: "true" }, ignore: [path, server_timeout], why: "errand's navigate replans when its way is blocked" }
  IsGoalNearby:
    as: condition
    args: { if: "false" }
    ignore: [path, proximity_threshold, max_robot_pose_search_dist]
    why: "errand's navigate does the whole way"
  PathExpiringTimer: { as: condition, args: { if: "false" }, ignore: [path, seconds], why: "errand's navigate replans itself" }
  IsWithinPathTrackingBounds:
    as: condition
    args: { if: "true" }
    ignore: [tracking_feedback, max_error_left, max_error_right, max_error_heading]
    why: "errand's navigate follows its own path"
  ArePosesNear: { as: condition, args: { if: "false" }, ignore: [ref_pose, target_pose, tolerance] }
  IsBatteryCharging: { as: condition, args: { if: "false" }, why: "errand does not read a battery" }
  IsBatteryLow: { as: condition, args: { if: "false" }, ignore: [min_battery, battery_topic, is_voltage], why: "errand does not read a battery" }
  # Refused, with the reason: no errand node does what they do.
  ComputePathThroughPoses:
    as: unsupported
    why: "errand's navigate drives to one goal; write one `navigate` per pose"
  NavigateThroughPoses:
    as: unsupported
    why: "errand's navigate drives to one goal; write one `navigate` per pose"
