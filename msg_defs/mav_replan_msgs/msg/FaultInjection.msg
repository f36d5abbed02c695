# Request to inject a thrust fault (only honoured when injection is enabled): the thrust fraction
# of one stage's engine against time, as core/flight/faults.py FaultProfile.
std_msgs/Header header          # stamp: sim time of the request (its freshness is judged by it)
string publisher                # fully qualified name of the node that asks (the launch's monitor)
uint32 sequence                 # the sender's own count of its messages of this type: 1, 2, 3, ... (each supersedes the last)
string auth                     # HMAC-SHA256 (hex) of a canonical encoding of every other field, keyed with
                                # the launch's per-run key (see mav_replan_ros/ros/provenance.py)
# profile: one of the PROFILE_* constants: one drop at the onset, a linear decay from the onset over
# duration_s, or a drop at the onset and a second one at t_second_s
string PROFILE_STEP="step"
string PROFILE_PROGRESSIVE="progressive"
string PROFILE_DOUBLE="double"
string profile                  # PROFILE_STEP | PROFILE_PROGRESSIVE | PROFILE_DOUBLE; empty: PROFILE_STEP
uint8 stage                     # the stage whose engine loses thrust: 1 (ascent) or 2 (orbit burn); 0: 1
float64 eta                     # remaining thrust fraction after the (first) drop, in [0, 1]
float64 at_time_s               # onset, sim time since launch [s]; negative: at once
float64 duration_s              # progressive: the linear decay from 1 to eta lasts this long [s] (> 0)
float64 t_second_s              # double: the second drop, sim time since launch [s] (after the onset)
float64 eta_second              # double: the thrust fraction after the second drop, in [0, 1]
