# Launch site, target orbit and the orbit-redecision thresholds.
# Schema: MissionParams in mav_replan_ros/core/config/declarations.py (types, units, bounds; unknown keys are refused).
launch:
  r_km: [-303.103, -3374.249, 238.074]   # MCI; at rest on the rotating surface, t = 0
target:
  altitude_km: 300.0        # a* = R_M + 300 km, circular
  inclination_deg: 29.5
  raan_deg: 253.2
safe_altitude_km: 250.0     # minimum safe circular orbit altitude
# Orbit-type decision on the verified terminal state (the paper's "negligible slack").
classification:
  altitude_tol_km: 0.5      # |h_f - h*| below this: target altitude reached
  eccentricity_tol: 1.0e-3  # e below this: circular
  plane_tol_deg: 0.05       # |i_f - i*| and |RAAN_f - RAAN*| below this: target plane reached
# "Reached": the truth state after cut-off is in the decided orbit. A: altitude,
# eccentricity and plane; B: altitude and eccentricity; C: eccentricity and the perigee floor;
# D: never. Looser than the decision's classification tolerances: these judge a flown orbit.
reached:
  altitude_tol_km: 1.0      # |h - h*| (A, B)
  eccentricity_tol: 1.0e-3  # e (A, B, C)
  plane_tol_deg: 0.05       # |i - i*| and |RAAN - RAAN*| (A)
  perigee_min_km: 250.0     # perigee altitude at or above this (C)
