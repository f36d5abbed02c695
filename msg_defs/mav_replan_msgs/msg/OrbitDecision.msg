# The orbit the vehicle is now going for.
std_msgs/Header header          # stamp: sim time of the decision
uint32 plan_id                  # the Plan this decision belongs to
string orbit_type               # "A" original, "B" rescue I, "C" rescue II, "D" mission failure
string description              # the orbit type in words
float64 target_altitude_km      # terminal altitude the plan reaches [km]
bool verified                   # the plan behind the decision was verified
string reason                   # why (e.g. solver status, fallback)
