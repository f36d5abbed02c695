# A replanned trajectory (the plan contract of the README in message form).
# orbit_type: one of the ORBIT_* constants, as OrbitDecision's (original, rescue I, rescue II, mission failure)
string ORBIT_ORIGINAL="A"
string ORBIT_RESCUE_I="B"
string ORBIT_RESCUE_II="C"
string ORBIT_FAILURE="D"
std_msgs/Header header          # stamp: sim time of publication
uint32 plan_id                  # increasing per replanner; 0 is the nominal plan
string publisher                # fully qualified name of the node that made the plan
string auth                     # HMAC-SHA256 (hex) of a canonical encoding of every other field, keyed with
                                # the launch's per-run key (see mav_replan_ros/ros/provenance.py)
string method                   # the planner: "sjtr" (a replan) | "sjtr-nominal" (the nominal ascent)
string status                   # why the solve ended, an open set that grows with the solver: "converged",
                                # "max_iterations", "time_budget", "stalled", "subproblem_failed",
                                # "propagation_failed", "no_thrust" (no solve: no thrust left); read
                                # converged and verified for the outcome
bool converged
bool verified                   # independently re-integrated and in agreement
uint32 iterations               # SCP iterations
float64 solve_time_s            # wall time of the solve [s]
float64 fault_time_s            # t_fail [s since launch]
float64 eta                     # remaining stage-1 thrust fraction [-]
float64 eta2                    # remaining stage-2 thrust fraction [-] (1: no stage-2 fault)
float64 stage2_thrust_scale     # the stage-2 rated thrust planned with / vehicle.yaml's [-] (the in-flight estimate; 0 reads as 1)
float64 stage2_isp_scale        # the stage-2 Isp planned with / vehicle.yaml's [-] (0 reads as 1)
float64 stage2_reserve_kg       # stage-2 propellant the plan leaves unburnt [kg]
string initial_phase            # flight phase of the initial state: one of PlanPhase's PHASE_* constants
float64 initial_time_s          # time of the initial state [s since launch]
float64[3] initial_position_m   # MCI [m]
float64[3] initial_velocity_mps # MCI [m/s]
float64 initial_mass_kg         # [kg]
float64[] initial_direction     # MCI unit thrust direction in force at the initial state, where the plan's burn starts (empty: none, the coast)
string orbit_type               # ORBIT_ORIGINAL | ORBIT_RESCUE_I | ORBIT_RESCUE_II | ORBIT_FAILURE ("A" to "D")
PlanPhase[] phases              # the phases still to fly from the initial state, in flight order
float64 cutoff_energy_j_kg      # stage-2 cut-off: the burn ends when v^2/2 - mu/r reaches this [J/kg];
                                # NaN: no cut-off rule, the burn ends at the orbit phase's last node time
OrbitState predicted            # the solver's predicted terminal state, stamped with the plan's end time
OrbitState verification         # the independent re-integration's terminal state (none: all 0, header.frame_id empty)
