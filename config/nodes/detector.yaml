# mav_fault_detector's ROS 2 parameters (ros2 params-file format): the node's defaults, loaded by
# `mav-replan launch` as --params-file. What each one is, its range and whether it is read-only:
# mav_replan_ros/ros/node_parameters.py (rclpy enforces them).
# The detector's thresholds are config/detector.yaml's (shared with the ROS-free closed loop);
# override them with -p NAME:=VALUE or a params file of your own, under their detector.yaml names.
/**/mav_fault_detector:
  ros__parameters:
    use_sim_time: true  # timers, stamps and /diagnostics on /clock (mav_replan_ros/ros/sim_clock.py)
    autostart: false
    config_dir: ''
    key_file: ''
    repeat_s: 0.02
    lockstep: false
