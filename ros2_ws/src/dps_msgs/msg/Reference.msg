# Desired path sample (published by dps_control/waypoint_node), earth-fixed NED frame.
# header.stamp is the simulation time this sample is valid at.
std_msgs/Header header
# The VesselState.step this sample belongs to (reference at t = step * dt).
uint64 step
# Reference-model pose (x m, y m, psi rad) and its rate (m/s, m/s, rad/s), earth frame.
float64[3] eta_d
float64[3] eta_d_dot
# Raw waypoint currently active (x m, y m, psi rad), the target of the reference model.
float64[3] eta_target
# Index of the active waypoint in the path table (0 = initial pose).
uint32 waypoint_index
# True once the path's end time has been reached: the run is complete.
bool finished
