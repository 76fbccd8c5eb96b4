# Measured actuators (leg i joins base point B_i to platform point P_i) at the sample time in header.stamp.
std_msgs/Header header
uint64 sample           # sample index k
float64[5] length       # leg lengths L_i = |P_i - B_i| (m)
float64[5] velocity     # leg velocities dL_i/dt (m/s)
