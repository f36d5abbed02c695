# mav_simulator's ROS 2 parameters (ros2 params-file format): the node's defaults, loaded by
# `mav-replan launch` as --params-file. What each one is, its range and whether it is read-only:
# mav_replan_ros/ros/node_parameters.py (rclpy enforces them). imu_rate_hz and imu_noise_mps2 are
# declared there from the core's IMU_RATE_HZ and config/dispersions.yaml's imu.noise_m_s2.
/**/mav_simulator:
  ros__parameters:
    use_sim_time: true  # it publishes /clock; its pacing is on a steady clock (mav_replan_ros/ros/sim_clock.py)
    autostart: false
    real_time_factor: 20.0
    imu_bias_mps2: 0.0
    drag_scale: 1.0
    seed: 0
    enable_fault_injection: false
    tick_hz: 50.0
    max_sim_time_s: 1500.0
    config_dir: ''
    wait_for_subscribers: 0
    wait_for_nav_subscribers: 0
    wait_for_injection: false
    start_timeout_s: 20.0
    lockstep: false
    lockstep_step_s: 0.5
    lockstep_coast_step_s: 10.0  # measured on case 2: 64 -> 52 s of wall time, 113 -> 89 s of CPU (chunks of 0.5 s in the coast)
    lockstep_timeout_s: 30.0
    dispersions: none
    key_file: ''
    freshness_s: 30.0
    nav_bound_m: 1000.0
