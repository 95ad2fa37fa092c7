# Thruster command answering one VesselState (published by dps_control, consumed by the plant).
# Body FSD frame, SI units. header.stamp equals the answered state's stamp.
std_msgs/Header header
# The VesselState.step this command answers.
uint64 step
# Saturated command (X N, Y N, N N*m), within the thruster limits of eq. 4.
float64[3] tau
# Command before saturation (X N, Y N, N N*m).
float64[3] tau_cmd
# True where tau_cmd was clipped to a limit (surge, sway, yaw).
bool[3] saturated
