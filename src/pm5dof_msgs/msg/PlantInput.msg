# What the plant actually applied over [t_k, t_k + 1 ms), stamped t_k.
std_msgs/Header header
uint64 sample           # sample index k
float64[5] force        # actuator force held over the sample (N)
float64[5] friction     # limb friction Ff at t_k (N); inside the integrator it follows the state
float64[5] disturbance  # task-space disturbance N held over the sample: x, y, z (N), alpha, beta (N m)
bool command_rejected   # true when the received command was not finite or above the force limit and a safe command was held instead
