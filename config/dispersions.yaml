# The truth model's dispersions: how the flown vehicle and Mars differ from the models
# the planner uses. core/flight/dispersions.py draws one set per flight from a seed; all values are
# 1 sigma. Where no number could be cited, the value is an engineering assumption and says so.
# Schema: DispersionSettings in mav_replan_ros/core/config/declarations.py (types, units, bounds; unknown keys are refused).
truncate_sigma: 3.0          # every normal draw is clipped to +-3 sigma (no 5-sigma engine in a 1 000-flight run)
atmosphere:
  # ln(rho / rho_model) of the whole profile: the density scale. Hess et al. (1979), JGR 84, 2923:
  # the Viking landers' daily-mean surface pressure has a seasonal cycle of 26 % of the mean, peak
  # to peak (+-13 %; a sinusoid's 1 sigma is 9 %); 10 % also covers dust-driven changes of the
  # scale height (engineering assumption).
  density_scale_sigma: 0.10
  # ln rho perturbation along altitude: harmonics of random amplitude and phase whose 1 sigma grows
  # linearly from sigma_surface at h = 0 to sigma_top at the atmosphere's top (mars.yaml).
  perturbation:
    sigma_surface: 0.03      # engineering assumption: a few percent of local, day-to-day variability near the surface
    sigma_top: 0.35          # Tolson et al. (1999), J. Spacecraft Rockets 36(3), 323: MGS aerobraking (100-130 km) confirmed 70 % 2-sigma natural variability
    wavelengths_km: [10.0, 30.0]  # engineering assumption: vertical structure of one to three scale heights (11.1 km)
engines:
  # Engineering assumption: thrust within 1 % flight to flight (for a solid motor, the propellant
  # temperature through the burn-rate sensitivity, and grain variation), Isp within 0.5 %.
  stage1: {thrust_sigma: 0.01, isp_sigma: 0.005}
  stage2: {thrust_sigma: 0.01, isp_sigma: 0.005}
mass:
  # engineering assumption: the stack weighed to ~0.15 % of 350 kg. The error is stage 1's (structure,
  # trapped residuals) and leaves at separation: the upper stage's dry mass sets the final-mass floor
  # and is known far better (a 0.5 kg unknown there would exceed the vehicle's 0.6 kg propellant margin).
  liftoff_sigma_kg: 0.5
  prop1_load_sigma: 0.002    # engineering assumption: stage-1 propellant load known to 0.2 % by weighing (0.4 kg of 196 kg)
  prop2_load_sigma: 0.002    # the same for stage 2 (0.1 kg of 51 kg): the vehicle estimate's prior on the mass at ignition
imu:
  # White noise per sample and axis, also the closed loop's and the simulator node's with the
  # dispersions off (their one source); twice an industrial MEMS IMU's (Movella MTi-300 datasheet: 60 ug/sqrt(Hz) over a
  # 375 Hz bandwidth, 0.011 m/s^2).
  noise_m_s2: 0.02
  bias_sigma_m_s2: 0.005     # engineering assumption: turn-on bias left after calibration, 0.5 mg (the MTi-300's in-run bias stability is 15 ug)
navigation:
  # Error of the state handed to the replanner: position and velocity one independent draw per
  # navigation state; the mass a bias drawn once per flight (an integrated-flow estimate drifts
  # slowly, it does not jump from one state to the next).
  # Engineering assumption: IMU propagation from the pad alignment with ground (relay / DSN)
  # tracking updates. 0.1 m/s moves the semi-major axis by ~0.2 km (2 a dv / v).
  position_sigma_m: 100.0
  velocity_sigma_m_s: 0.1
  mass_sigma_kg: 0.2         # engineering assumption: stage-2 mass from propellant gauging and the integrated flow, 0.4 % of its 51 kg
faults:
  # The Monte Carlo's random faults (core/flight/faults.py random_fault): the stage and the kind
  # are drawn independently; each range is [low, high] of a uniform draw.
  stage2_share: 0.15         # the share of stage-2 faults (in the orbit burn); the rest are stage 1's
  kind_shares: {step: 0.60, progressive: 0.25, double: 0.15}
  eta_range: [0.15, 0.5]     # the paper's Monte Carlo range of eta (Section IV-A), for both stages' drops; also studies/sampling.py's
  decay_range_s: [1.0, 5.0]  # progressive: the decay's duration [s]
  second_delay_range_s: [2.0, 10.0]  # double: the second drop this long after the first [s]
  second_ratio_range: [0.5, 0.9]     # double: eta_second / eta
