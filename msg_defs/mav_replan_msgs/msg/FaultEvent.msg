# A thrust drop declared by the fault detector from IMU specific force: the first declaration of
# a fault, or a re-declaration when the thrust estimate has moved (a progressive decay, a second drop).
std_msgs/Header header          # stamp: sim time of the IMU sample that made the declaration
string publisher                # fully qualified name of the node that declared the fault (the run's detector)
string auth                     # HMAC-SHA256 (hex) of a canonical encoding of every other field, keyed with
                                # the launch's per-run key (see mav_replan_ros/ros/provenance.py)
float64 detection_time_s        # sim time when the fault was declared [s since launch]
float64 estimated_fault_time_s  # estimated onset of the thrust drop (of the move, for a re-declaration) [s since launch]
float64 estimated_eta           # estimated remaining thrust fraction of the stage [-], in [0, 1]
float64 confidence              # 0..1: persistence-weighted agreement of the samples
uint32 samples                  # IMU samples the declaration rests on
uint8 STAGE_ONE=1
uint8 STAGE_TWO=2
uint8 stage                     # the stage whose thrust dropped: 1 (ascent) or 2 (orbit burn)
uint32 sequence                 # 1 for the detector's first declaration, then 2, 3, ... (each supersedes the last)
