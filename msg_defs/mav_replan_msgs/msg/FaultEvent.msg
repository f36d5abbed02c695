# A thrust-drop fault declared by the fault detector from IMU specific force.
std_msgs/Header header          # stamp: sim time of the declaration
float64 detection_time_s        # sim time when the fault was declared [s since launch]
float64 estimated_fault_time_s  # estimated onset of the thrust drop [s since launch]
float64 estimated_eta           # estimated remaining thrust fraction [-]
float64 confidence              # 0..1: persistence-weighted agreement of the samples
uint32 samples                  # IMU samples the declaration rests on
