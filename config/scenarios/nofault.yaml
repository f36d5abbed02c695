# No fault: the nominal ascent to the target orbit.
name: nofault
fault: null
real_time_factor: 20.0
seed: 0
