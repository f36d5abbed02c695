# Request to inject a stage-1 thrust-drop fault (only honoured when injection is enabled).
float64 eta                     # remaining thrust fraction after the fault, in [0, 1]
float64 at_time_s               # sim time of the fault since launch [s]; negative: at once
