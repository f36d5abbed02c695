# A state and its orbit at a time (MCI frame, SI units): the terminal state of a plan (predicted or
# re-integrated) or the state the simulator's flight ended in. The orbit elements are 0 where there
# is no orbit: a plan without a trajectory, a flight that ended in an impact or at the time limit.
std_msgs/Header header          # stamp: sim time of the state; frame_id: "mci" (the inertial frame)
float64[3] position_m           # [m]
float64[3] velocity_mps         # [m/s]
float64 mass_kg                 # [kg]
float64 altitude_m              # |r| - R_Mars [m]
float64 eccentricity            # [-]
float64 inclination_rad         # [rad]
float64 raan_rad                # right ascension of the ascending node, in [0, 2 pi) [rad]
float64 delta_h_m               # |r| - target orbit radius [m]
float64 delta_i_rad             # inclination - target inclination [rad]
float64 delta_raan_rad          # RAAN - target RAAN, wrapped to [-pi, pi) [rad]
