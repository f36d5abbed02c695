# One flight phase of a plan.
string name                     # "ascent" | "coast" | "orbit"
float64[] t_s                   # node times since launch [s], increasing (a coast gives its two ends)
float64 thrust_n                # thrust of the phase [N] (eta T1, 0, or T2)
float64 isp_s                   # specific impulse [s] (0 in the coast)
float64[] u                     # unit thrust directions, MCI, flattened [x0 y0 z0 x1 ...] (empty in the coast)
float64 drop_mass_kg            # mass dropped at the phase start [kg] (stage-1 dry mass on "orbit")
