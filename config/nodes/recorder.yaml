# mav_recorder's ROS 2 parameters (ros2 params-file format): the node's defaults, loaded by
# `mav-replan launch` as --params-file. What each one is, its range and whether it is read-only:
# mav_replan_ros/ros/node_parameters.py (rclpy enforces them).
/**/mav_recorder:
  ros__parameters:
    use_sim_time: true  # timers, stamps and /diagnostics on /clock (mav_replan_ros/ros/sim_clock.py)
    autostart: false
    output: bags/run.mcap
    chunk_size: 1048576
    flush_period_s: 0.5
    metadata_json: '{}'
    foxglove_port: -1
