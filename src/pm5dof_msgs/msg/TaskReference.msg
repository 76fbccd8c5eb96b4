# Desired end-effector motion (the leading signal) at the sample time in header.stamp.
# Coordinates q = [x, y, z, alpha, beta] of o' (bottom centre of the end-effector) in the base frame.
std_msgs/Header header
uint64 sample           # sample index k, t_k = k * 1 ms
float64[5] q            # desired pose: x, y, z (m), alpha, beta (rad)
float64[5] qd           # desired velocity: m/s, rad/s
float64[5] qdd          # desired acceleration: m/s^2, rad/s^2
