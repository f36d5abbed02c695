# The orbit the vehicle is now going for.
# orbit_type: one of the ORBIT_* constants (the orbit types of the decision rules, paper Section II-C)
# the original target orbit
string ORBIT_ORIGINAL="A"
# rescue orbit I: the target altitude, the plane deviates
string ORBIT_RESCUE_I="B"
# rescue orbit II: below the target altitude, at or above the safe altitude
string ORBIT_RESCUE_II="C"
# mission failure: no safe circular orbit (no feasible plan, an escape or suborbital state, an orbit
# not circular, or a perigee below the safe altitude)
string ORBIT_FAILURE="D"
std_msgs/Header header          # stamp: sim time of the decision
string publisher                # fully qualified name of the replanner that decided
uint32 sequence                 # the sender's own count of its messages of this type: 1, 2, 3, ... (each supersedes the last)
string auth                     # HMAC-SHA256 (hex) of a canonical encoding of every other field, keyed with
                                # the launch's per-run key (see mav_replan_ros/ros/provenance.py)
uint32 plan_id                  # the Plan this decision belongs to
string orbit_type               # ORBIT_ORIGINAL | ORBIT_RESCUE_I | ORBIT_RESCUE_II | ORBIT_FAILURE ("A" to "D")
string description              # the orbit type in words
float64 target_altitude_m       # terminal altitude the plan reaches [m] (the nominal plan's: the target altitude)
bool verified                   # the plan behind the decision was verified
string reason                   # why (e.g. solver status, fallback)
