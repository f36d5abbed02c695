# mav_scene's ROS 2 parameters (ros2 params-file format): the node's defaults, loaded by
# `mav-replan launch` as --params-file. What each one is, its range and whether it is read-only:
# mav_replan_ros/ros/node_parameters.py (rclpy enforces them).
/**/mav_scene:
  ros__parameters:
    use_sim_time: true  # timers, stamps and /diagnostics on /clock (mav_replan_ros/ros/sim_clock.py)
    config_dir: ''
    plan_samples: 200
    track_period_s: 2.0
    publish_period_s: 5.0
    max_track_points: 1000
    ring_points: 181
    key_file: ''
