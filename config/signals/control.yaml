# Section 5.3: x = 0.1 sin wt, y = 0.1 cos wt, z = -0.65 + 0.1 cos wt, alpha = beta = pi/10 sin wt.
# A leading signal (docs/model.md, "Trajectories"): each coordinate of q = [x, y, z, alpha, beta] follows
# q_i(t) = offset_i + amplitude_i sin(omega t + phase_i); units m and rad, omega in rad/s.
/**:
  ros__parameters:
    signal:
      name: control
      offset: [0.0, 0.0, -0.65, 0.0, 0.0]
      amplitude: [0.1, 0.1, 0.1, 0.3141592653589793, 0.3141592653589793]
      phase: [0.0, 1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
      omega: 6.283185307179586
