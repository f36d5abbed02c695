# The thrust-drop detector (core/flight/detection.py): the same settings for the ROS detector node
# and the ROS-free closed loop. A sample is anomalous when its eta estimate is below threshold.
# Schema: DetectorSettings in mav_replan_ros/core/config/declarations.py (types, units, bounds; unknown keys are refused).
threshold: 0.9        # eta_hat below this is anomalous
persistence: 4        # consecutive anomalous samples that declare the fault
min_time_s: 0.5       # samples before this time after lift-off are ignored
redeclare_delta: 0.03 # after a declaration: a move of the eta estimate by more than this declares again
# a re-declaration's running estimate must have stayed moved, and settled, this long [s]. Half a
# second is 5 samples of the graph's 10 Hz IMU; a replan takes 0.1 to 1 s.
settle_s: 0.5
burnout_margin_kg: 0.05  # a stage within this of its burn-out mass [kg] is not watched
