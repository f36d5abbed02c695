# SJTR settings (paper Section IV; docs/problem.md, "Method settings").
# Schema: SolverParams in mav_replan_ros/core/config/declarations.py (types, units, bounds; unknown keys are refused).
nodes: 30                               # CGL nodes per phase: N (N + 1 points); the smallest N that keeps every orbit type of N = 100 (benchmarks/resolution_study.py, docs/method.md, "Resolution")
trust_region:
  initial: {u: 0.5, t_s: 6.0}           # radii on u1/u3 (each component) and t2f/t3f
  # radii for a guess of the whole solution near the optimum (the neighbour fit, the previous
  # plan): a cold-sized region first costs 2-4 rejected steps there (measured)
  initial_warm: {u: 0.02, t_s: 0.5}
  min:     {u: 1.0e-4, t_s: 0.01}
  max:     {u: 1.0, t_s: 120.0}         # the time radius may grow well past 6 s (docs/problem.md)
  shrink: 0.5
  grow: 3.0
  accept_ratio: 0.1                     # actual/predicted merit reduction below this: reject
  grow_ratio: 0.75                      # above this (and at the boundary): grow
  # An accepted step whose time part reaches the radius turning back on the last one halves the
  # time radius, and a turned step never grows it (trust_region.TrustRegion.accepted): the phase
  # times zig-zag across their optimum at the radius, which the model (first order in them) cannot
  # see while the ratio stays good. P2 rescues of 20 C faults: 406 -> 287 iterations, orbits within
  # 0.1 km (docs/method.md, "The trust region and the step").
  shrink_on_turn: true
  edge: 0.9                             # a step beyond this fraction of a radius reached the boundary (grow, shrink_on_turn)
tolerances:                             # successive-iterate convergence (paper Section IV-A)
  position_m: 1.0
  velocity_m_s: 0.1
  mass_kg: 0.1
  control: 1.0e-3
  time_s: 0.1
# Terminal penalty weights on [|r|-a*, |v|-v*, r.v, r.1h, v.1h]; phi is made dimensionless
# (lengths by a*, speeds by sqrt(mu/a*)) before the weights apply.
penalty_weights: [1.0e+7, 1.0e+7, 1.0e+7, 6.0e+5, 6.0e+5]
max_iterations: 60
time_budget_s: 5.0
linearisation: exact                    # exact (implicit-function sensitivity) | frozen (dG/dX ignored)
picard:
  tol: 1.0e-12                          # fixed-point tolerance on nondimensional states
  max_iter: 200
min_coast_s: 0.0
# A stage-1 eta below this is "no thrust": the replan is a type-D plan (status no_thrust), with
# no solve (a burn time of propellant / (eta mdot) grows without bound as eta goes to 0).
eta_floor: 0.02
# Stage-2 propellant the plans leave unburnt: the final-mass floor of eq. 13 raised by this. 0 for
# the paper's problem; a replan in flight adds the vehicle estimate's reserve (core/flight/vehicle_estimate.py).
propellant_reserve_kg: 0.0
initial_guess:
  pitch_deg: 20.0                       # final pitch of the ascent-direction blend
verification:                           # re-integration vs. prediction
  # The independent check: RK45 (Dormand-Prince 5(4): scipy's method and step control on plain
  # numbers, core/planning/dormand_prince.py) on the physical density (atol = rtol x (1e7 m, 1e4 m/s,
  # 100 kg)). Chosen by benchmarks/verification_tolerance.py on 42 plans: against DOP853 at rtol
  # 1e-12 its worst error is 3.0 % / 4.7 % / 0.9 % of the position / velocity / plane tolerances
  # below (the requirement: 10 %), at a median 396 right-hand sides per plan, 4.5x fewer than
  # DOP853 at 1e-11 (1764). RK45 3e-9 passes too, by a hair (9.7 % of the velocity tolerance).
  method: RK45
  rtol: 1.0e-9
  position_tol_m: 100.0
  velocity_tol_m_s: 0.1
  angle_tol_deg: 0.01
  # The bounds of every re-integrated flight (core/planning/reintegration.py fly: the verification,
  # the nominal, the state carried ahead). The four paper cases take 100-210 DOP853 steps at rtol
  # 1e-11 and 0.2-0.3 s (fewer at the verification's RK45 1e-9: 45-46 on cases 1-2); the cap is
  # 50 times that, the budget the solver's default time_budget_s.
  max_steps: 10000                      # integrator steps of one flight
  wall_budget_s: 5.0                    # wall-clock seconds of one flight
# The cap on the thrust-sphere curvature correction's alpha (scp/curvature.py: the cone |u| <= 1
# lends the model a curvature along the sphere that the merit does not have; the correction takes
# up to this fraction of it away, following the ratio). 0: none. 0.5 ended some rescues 0.8 km low.
curvature_correction: 0.3
# A secant curvature of the merit along the burn's shift (t2f and t3f together), from the accepted
# steps, in solves from a close guess (scp/time_curvature.py): the subproblem is otherwise linear in
# the times, so every time step runs to the radius and zig-zags across an interior optimum (a B
# plan's coast, P2's), or creeps 0.5 -> 1.5 -> 4.5 s to a warm coast 10-25 s off. On the 1 000
# faults of `evaluate --seed 2`: 2 797 -> 2 628 iterations, the 20 longest 287 -> 244.
time_curvature: true
# A pair counts when its time step is mostly a shift: |v . s| at least this fraction of |s| (the
# secant along v is otherwise the cross-curvature with the burn's length as much as along v).
time_curvature_shift: 0.5
# Proximal weights (nondimensional) on the step of u and of (t2f, t3f): the least-change step
# among the many that satisfy the linearised terminal rows equally well.
proximal: {u: 3.0e-4, t: 0.0, min: 1.0e-6, grow: 10}
# Converged also when the subproblem predicts a merit reduction below abs + rel * merit: a
# stationary point of the penalised problem. One merit unit is one nondimensional time unit of
# burn (1086 s), so abs = 1e-4 is 0.11 s of stage-2 burn (28 g of propellant), the
# paper's own 0.1 s time tolerance; on a penalised
# merit one unit is 1e-7 of relative radius (0.37 m), so rel = 1e-5 is a few metres of slack on
# the largest merits (1e5-1e6: plans decided D far from any orbit), millimetres on a B plan's
# (1e3), and on P2's (10-20, a merit unit 3.7 km of altitude) under a metre. Against 1e-6:
# 2 857 -> 2 794 iterations on the 1 000 faults of `evaluate` seed 2, every type kept.
# early_exit: also converged after an interior step the model predicted to within that threshold
# (what is left to gain is then below it too; saves the one confirming subproblem).
# physical: also converged when the model step (interior, or cut short by a region no smaller
# than the tolerances) would move the burn by less than the time tolerance and every terminal row
# by less than this fraction of the verification tolerance of its kind, at full thrust to that
# fraction of the velocity tolerance; a converged plan short of full thrust is restarted at it
# (iteration.Search.negligible, solver.SJTRSolver.restart_at_full_thrust). 0: neither. The
# merit's 1e7 weights otherwise keep a solve on millimetres.
# objective: that fraction for an objective row (P2's terminal radius, which it maximises) while
# the iterate lies at least decision_margin_km from every altitude where a circular orbit changes
# type (the safe altitude, the target's band). P2 climbs linearly, each step gaining ~0.8 of the
# last: at 0.3 the 21 slowest rescues of `evaluate` seed 2 took 221 -> 150 P2 iterations and ended
# 0.02-0.29 km lower, every type kept (docs/method.md, "The trust region and the step"); within the
# margin, where the orbit type depends on it, the rows' own 0.1.
stationary: {abs: 1.0e-4, rel: 1.0e-5, early_exit: true, physical: 0.1, objective: 0.3, decision_margin_km: 1.0}
clarabel:
  iterative_refinement: false   # 2x faster subproblems, same answers on the reference cases
  # gap and feasibility tolerance of each subproblem. 1e-8 (Clarabel's default) costs more
  # interior-point iterations and, with the 1e7 penalty weights, ends some subproblems inexact,
  # which stalled 5 % of 40 random cold solves; 1e-5 converged all 40, final masses within 0.03 kg.
  tol: 1.0e-5
# The solver's density goes to zero continuously at 120 km over this taper (see dynamics.Model).
density_taper_km: 2.0
# Smoothness of the thrust direction, eps * sum |u_{j+1} - u_j|^2 / dtau_j (merit units). Picks the
# smoothest plan where the terminal rows leave the directions free (type A); ~1e-5 of merit on a
# smooth profile, i.e. ~0.01 s of burn.
smoothing: 1.0e-5
# Subproblem term -eps * sum_j uhat_j . u_j (uhat: the iterate's directions): zero pull along the
# sphere at u = uhat, a push outward onto |u| = 1 only. Keeps the lossless relaxation tight with
# the loose conic tolerance: max | |u| - 1 | went from up to 0.18 (a non-throttleable thrust
# "throttled") to 4.5e-5 on 16 faults, all verified, masses within 0.05 kg. Not part of the merit.
radial_reward: 1.0e-4
# The radial reward of replans without an ascent (from the coast or the stage-2 burn), which also
# refine each Clarabel solve (the "late" settings, scp/subproblem.py). Measured on the four cases
# from 7 states each along the coast and the stage-2 burn, with and without a 0.05 % velocity
# error, cold and warm (112 solves): with the stage-1 settings 16 ended unverified, 12 of them
# case 1's throttled plans (type A leaves the burn length free, so |u| < 1 on a burn that cannot
# throttle costs the penalised merit little: |u| down to 0.7, ~0.165 kg short); with these, 5 (one
# of case 1's; the other 4 are warm replans 20 s before the end of a burn to depletion, the
# end-of-burn degeneracy, which fail either way). Setting Clarabel up anew per solve
# (re-equilibrating) helped case 1 and cost cases 2-4 more.
late_radial_reward: 3.0e-3
# Iterations the restart at full thrust may take (scp/solver.py, SJTRSolver.restart_at_full_thrust).
# Measured: of the 4 restarts in the replans of 20 Monte Carlo flights (benchmarks/cycle_replans.py),
# the 3 that converged took 2-3 iterations, the fourth ran 25 without; case 1's burn replan from a
# guess throttled to 0.8 took 3. 30, not 10: with the time curvature, fault 187 of
# `evaluate --seed 2` (a D plan, warm) first stops throttled after 14 iterations and its restart
# needs 13 more (48 in one solve before). One that does not converge keeps the throttled answer.
restart_iterations: 30
terminal:                               # the downgrade problems' terminal parts (scp/terminal.py)
  # P2 and P3 say nothing about propellant; where their optimum leaves it free (a reachable plane,
  # say) the burn would be arbitrary and the thrust could be wasted (|u| < 1). This weight on
  # (t3f - t2f), a thousandth of P4's and P5's, breaks that tie towards the shortest burn.
  tie_break: 1.0e-3
  # P4 has no final-mass floor: its burn t3f - t2f is capped at this share of the stage-2
  # ignition mass burnt.
  p4_burn_share: 0.9
