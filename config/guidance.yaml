# The guidance cycle (core/flight/cycle.py): when the replanner replans, from which state, what it
# flies and what it decides; the same rules in the ROS graph and the ROS-free closed loop.
# Schema: GuidanceParams in mav_replan_ros/core/config/declarations.py (types, units, bounds; unknown keys are refused).
cadence:
  burn_s: 20.0              # periodic replans in the stage-1 and stage-2 burns (benchmarks/cadence_study.py)
  coast_s: 150.0            # periodic replans in the coast: nothing but drag and navigation error acts there
  final_hold_s: 15.0        # no replan starts this close to the planned orbit-burn end; the energy cut-off ends the burn
  ascent_margin_kg: 0.5     # no replan starts in the last this much of stage-1 propellant (it waits for the coast)
failures:
  retry_s: 1.0              # a failed replan (no plan, not verified, refused by the vehicle, lost) is retried this soon
  cold_after: 3             # failed replans in a row after which the retries start cold
  d_after_s: 30.0           # after a fault estimate, this long without a verified replan decides D
look_ahead:
  # a replan starts from the state predicted margin x (sim seconds per compute second) x (expected
  # compute time) ahead; periodic replans and replans on a new fault estimate are measured apart.
  # The further ahead, the more a slower computer loses (benchmarks/look_ahead_horizon.py). Chosen on
  # seed 1's 1 000 faulted flights at K = 30 (--ceiling): with 2.5, 1.2 and 20 iterations the ceiling
  # was attained on 79.8 % (K = 1: 82.1 %), with 1.2, 1.2 and 5 on 81.5 %.
  margin_periodic: 1.2
  margin_fault: 1.2
  prior_s: 0.6              # the expected compute time of a replan before one was measured [s of compute]
  window: 5                 # the recent replans of each kind the expectation takes the largest of
  fault_replan_iterations: 5  # a fault replan is also expected to take this many SCP iterations at the recent replans' cost (p50 4.5 in stage 1, 6 in stage 2: benchmarks/fault_replan_guess.py)
  min_s: 0.0                # the shortest look-ahead [s of sim time]
  max_s: 60.0               # the longest: half the vehicle's plan-start window (acceptance.max_gap_s)
decisions:
  upgrade_plane_share: 0.5  # an A plan counts as A for moving a decision up only with its plane within this share of mission.yaml's plane tolerance
vehicle_estimate:
  # the stage-2 estimate from the IMU's specific force (core/flight/vehicle_estimate.py)
  settle_s: 2.0             # samples this soon after ignition or a stage-2 fault declaration are not fitted
  min_span_s: 5.0           # the fit is used once it spans this much burn
  chain_stale_s: 1.0        # the rocket-equation mass is not used once the IMU has been silent this long
  chain_gate_sigma: 4.0     # nor when it is this many sigma from the navigation mass (an IMU or engine gone wrong)
  # the propellant reserve is reserve_sigma x sigma of the propellant left at the stage-2 burn's end
  # (core/flight/vehicle_estimate.py): as the burn will end knowing it while A is decided, as known
  # now below A (core/flight/cycle.py). Chosen on the first 400 faulted flights of seed 1 (--ceiling)
  # with today's knowledge on every flight (commit 21d833a): at 1 sigma 308 of 315 decided orbits
  # reached (97.8 %), ceiling attained 77.2 %; at 2 sigma 319 of 319 (100 %), 72.6 %: the misses at
  # 1 sigma are stage-2 faults that run dry.
  reserve_sigma: 2.0
  # while A is decided, the reserve is keep_a_reserve_sigma x the sigma the burn will end with. Chosen
  # on seed 1's 1 000 faulted flights: at 2.0 A reached on 421, decided orbits 811 of 814 (99.6 %),
  # ceiling attained 81.2 %; at 1.5 430, 809 of 812 (99.6 %), 82.1 %; at 1.0 436, 806 of 813 (99.1 %):
  # 4 flights decided A run dry.
  keep_a_reserve_sigma: 1.5
acceptance:
  # What the vehicle checks before it flies a plan, whoever sent it (core/flight/plan_acceptance.py).
  unit_tol: 1.0e-3           # | |u| - 1 | at any node (the solver's own is 4.5e-5)
  stage1_rel_tol: 1.0e-6     # stage 1's thrust and Isp against vehicle.yaml's (relative)
  max_gap_s: 120.0           # a plan starts at most this far from now [s]
  # the plan's initial state against the vehicle's carried to the plan's start on a straight line;
  # the tolerances grow with the time gap dt, since the replanner predicts ahead
  position_tol_m: 2000.0     # + position_growth_m_s2 x dt^2
  position_growth_m_s2: 30.0 # ~ half of the largest thrust acceleration
  velocity_tol_m_s: 50.0     # + velocity_growth_m_s2 x |dt|
  velocity_growth_m_s2: 60.0
  mass_tol_kg: 2.0           # + the largest mass flow x |dt|; a burn may also burn this much more than the stage's propellant
  burn_margin_s: 1.0         # and last this much longer
