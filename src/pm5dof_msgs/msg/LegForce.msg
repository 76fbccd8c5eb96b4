# Actuator force command computed from sample k (stamp t_k), applied by the plant over [t_k, t_k + 1 ms).
std_msgs/Header header
uint64 sample           # sample index k the command answers
float64[5] force        # axial leg forces F_i (N), positive pushing the platform away from the base point
string controller       # the law that computed it: "pd", "feedforward", "computed_torque"
