# The paper's case 1 (t_fail, eta) injected on the nominal ascent.
name: case1
fault: {t_fail_s: 30.06, eta: 0.4684}
real_time_factor: 20.0
seed: 0
lead_s: 2.0          # least replanner look-ahead [s of sim time]; it grows with the measured sim rate
dispersions: none    # the planner's own model: the paper's case as published
warm_start: neighbour
