# The orbit the vehicle is now going for.
std_msgs/Header header          # stamp: sim time of the decision
string publisher                # fully qualified name of the replanner that decided
uint32 sequence                 # the sender's own count of its messages of this type: 1, 2, 3, ... (each supersedes the last)
string auth                     # HMAC-SHA256 (hex) of a canonical encoding of every other field, keyed with
                                # the launch's per-run key (see mav_replan_ros/ros/provenance.py)
uint32 plan_id                  # the Plan this decision belongs to
string orbit_type               # "A" original, "B" rescue I, "C" rescue II, "D" mission failure
string description              # the orbit type in words
float64 target_altitude_km      # terminal altitude the plan reaches [km]
bool verified                   # the plan behind the decision was verified
string reason                   # why (e.g. solver status, fallback)
