# mav_replanner's ROS 2 parameters (ros2 params-file format): the node's defaults, loaded by
# `mav-replan launch` as --params-file. What each one is, its range and whether it is read-only:
# mav_replan_ros/ros/node_parameters.py (rclpy enforces them).
/**/mav_replanner:
  ros__parameters:
    use_sim_time: true  # timers, stamps and /diagnostics on /clock (mav_replan_ros/ros/sim_clock.py)
    autostart: false
    warm_up: true
    stale_after_s: 2.0
    lead_s: 2.0
    expected_solve_s: 0.6
    cadence_s: 0.0
    compute_scale: 0.0
    lockstep: false
    warm_start: neighbour
    config_dir: ''
    max_iterations: 0
    time_budget_s: 0.0
    solver_process: true
    solver_start_s: 20.0
    liveliness_heartbeat: false
    key_file: ''
    detector_name: mav_fault_detector
    freshness_s: 30.0
