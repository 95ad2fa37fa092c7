# State of the simulated vessel at one integration step (published by dps_sim/plant_node).
# Frames: eta in the earth-fixed NED frame (x north, y east, psi from north, positive
# clockwise seen from above); nu and tau in the body FSD frame (x forward, y starboard, z down).
# header.stamp is the simulation time t = step * dt; header.frame_id is the earth frame (odom_ned).
std_msgs/Header header
# Integration step index k (0 at the initial state).
uint64 step
# Pose (x m, y m, psi rad), psi wrapped to (-pi, pi].
float64[3] eta
# Body velocity (u m/s, v m/s, r rad/s).
float64[3] nu
# Thruster force actually applied over the step that ended here, after saturation
# (X N, Y N, N N*m); zero at step 0.
float64[3] tau
