# The pacing of a lockstep graph (mav-replan launch --lockstep): how far in sim time a node has
# taken its inputs and, from the replanner, how far the simulator may fly before it hears again.
std_msgs/Header header          # stamp: sim time of the newest sample taken (through_s)
string publisher                # fully qualified name of the sender (the run's detector or replanner)
string auth                     # HMAC-SHA256 (hex) of every other field with the run's key (mav_replan_ros/ros/provenance.py)
uint32 sequence                 # the sender's own count: 1, 2, 3, ...
float64 through_s               # every sample up to this sim time is taken [s since launch]
float64 hold_s                  # the replanner's: fly no further than the first sample at or after this [s]; inf: no hold
uint32 plan_id                  # the replanner's: the newest plan it published (fly past nothing before it is in)
uint32 declaration              # the detector's: the sequence of its newest declaration (0: none)
