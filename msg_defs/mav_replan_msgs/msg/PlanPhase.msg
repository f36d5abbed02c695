# One flight phase of a plan.
# name: one of the PHASE_* constants, in flight order: stage 1's ascent, the coast, stage 2's orbit burn
string PHASE_ASCENT="ascent"
string PHASE_COAST="coast"
string PHASE_ORBIT="orbit"
string name                     # PHASE_ASCENT | PHASE_COAST | PHASE_ORBIT
float64[] t_s                   # node times since launch [s], increasing (a coast gives its two ends)
float64 thrust_n                # thrust of the phase [N] (eta T1, 0, or T2)
float64 isp_s                   # specific impulse [s] (0 in the coast)
float64[] u                     # unit thrust directions, MCI, flattened [x0 y0 z0 x1 ...] (empty in the coast)
float64 drop_mass_kg            # mass dropped at the phase start [kg] (stage-1 dry mass on PHASE_ORBIT after a coast)
