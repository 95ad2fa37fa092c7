# Internal state of the controller for one step (published by dps_control on controller/status).
# Per-DOF arrays are ordered (surge, sway, yaw) in the body FSD frame.
std_msgs/Header header
# The VesselState.step this status belongs to.
uint64 step
# Controller name: fuzzy, mcf, afc, rafc or pid.
string controller
# Filtered error s = e_dot + lambda e (m/s, m/s, rad/s); zero for controllers without one.
float64[3] s
# Robust term delta_RC = k_RC s subtracted from the fuzzy output (N, N, N*m); zero except rafc.
float64[3] delta_rc
# Summary of the fuzzy consequents theta_i (adaptive parameters) per DOF (N, N, N*m):
# minimum, maximum and Euclidean norm over the 25 rules.
float64[3] theta_min
float64[3] theta_max
float64[3] theta_norm
# True where the box projection onto [delta_min, delta_max] clipped an update this step.
bool[3] projection_active
