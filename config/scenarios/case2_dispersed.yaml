# The paper's case 2 (t_fail, eta) injected on the ascent of a dispersed vehicle: the truth model
# draws config/dispersions.yaml (density, thrust, Isp, masses, IMU, navigation error) from the seed.
# The default scenario of `mav-replan launch` and scripts/run.sh.
name: case2_dispersed
fault: {t_fail_s: 36.78, eta: 0.2412, profile: step, stage: 1}
dispersions: default
seed: 7
real_time_factor: 10.0 # sim s per wall s. The replanner's look-ahead grows with it (margin x rtf x the expected solve):
                       # a few s of sim here, under guidance.yaml's 20 s cadence (the cycle waits for each plan to start
                       # before the next periodic replan). Measured: B reached at 10 (2 runs) and at 20 (1 run)
lead_s: 2.0          # least replanner look-ahead [s of sim time]; it grows with the measured sim rate
warm_start: neighbour
