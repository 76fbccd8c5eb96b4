# An end-effector state at the sample time in header.stamp: ground truth or an estimate.
std_msgs/Header header
uint64 sample           # sample index k
float64[5] q            # pose: x, y, z (m), alpha, beta (rad)
float64[5] qd           # velocity: m/s, rad/s
float64 gamma           # dependent pitch angle from the SPR constraint, eq. 4 (rad)
string source           # "truth", or the estimator: "dnn", "newton", "hybrid"
bool valid              # false when the estimate is not to be trusted (out of the trained region, no convergence)
uint32 iterations       # iterations the estimator took (0 for truth and the plain DNN)
