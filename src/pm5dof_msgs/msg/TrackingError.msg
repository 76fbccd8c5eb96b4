# How far truth is from the reference at the sample time in header.stamp, at the display rate (the scene node).
std_msgs/Header header
uint64 sample           # sample index k
float64[5] error        # q_d - q: x, y, z (m), alpha, beta (rad)
float64 position_error  # |T_d - T|, the distance of o' from where it should be (m)
string controller       # the law in use: the newest command's
