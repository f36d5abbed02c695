# Vehicle state as the simulator integrates it (MCI frame, SI units).
std_msgs/Header header          # stamp: sim time; frame_id: "mci"
string publisher                # fully qualified name of the simulator
uint32 sequence                 # the sender's own count of its messages of this type: 1, 2, 3, ... (each supersedes the last)
string auth                     # HMAC-SHA256 (hex) of a canonical encoding of every other field, keyed with
                                # the launch's per-run key (see mav_replan_ros/ros/provenance.py)
float64 t_s                     # time since launch [s]
float64[3] position_m           # MCI position [m]
float64[3] velocity_mps         # MCI inertial velocity [m/s]
float64 mass_kg                 # total mass [kg]
uint8 STAGE_ONE=1
uint8 STAGE_TWO=2
uint8 stage                     # stage attached and (possibly) burning
# phase: one of the PHASE_* constants: stage 1 burning, the coast, stage 2 burning, stage 2's burn
# ended (cut-off or propellant spent: the flight is over), the vehicle went below the surface
string PHASE_ASCENT="ascent"
string PHASE_COAST="coast"
string PHASE_ORBIT="orbit"
string PHASE_DONE="done"
string PHASE_IMPACT="impact"
string phase                    # PHASE_ASCENT | PHASE_COAST | PHASE_ORBIT | PHASE_DONE | PHASE_IMPACT
float64 thrust_n                # thrust being produced [N]
float64[3] thrust_direction     # unit thrust direction, MCI (zero when not thrusting)
float64 altitude_m              # |r| - R_Mars [m]
