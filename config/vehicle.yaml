# Two-stage MAV (paper Table 1). Burn-out is governed by propellant (docs/problem.md, "Vehicle").
# Schema: VehicleParams in mav_replan_ros/core/config/declarations.py (types, units, bounds; unknown keys are refused).
payload_kg: 5.0
stage1:
  dry_mass_kg: 27.6
  propellant_kg: 196.0
  isp_s: 293.0
  thrust_N: 9000.0
stage2:
  dry_mass_kg: 70.4
  propellant_kg: 51.0
  isp_s: 315.0
  thrust_N: 800.0
# The attitude control's turn rate: a replan starts from the thrust direction in force and turns
# away from it no faster than this (core/scp/slew.py). At 5 deg/s three of the 1 000 faulted
# flights of seed 1 lost A (stage-2 drops after 640 s: the late replans converged but missed their
# re-integration by 12-15 m/s); at 20 deg/s all three reach A.
slew_rate_deg_s: 20.0
