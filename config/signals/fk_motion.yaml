# Section 5.1, Fig. 8: x = 0.14 sin wt, y = 0.14 cos wt, z = -0.65 + 0.12 cos wt, alpha = beta = 0.
# A leading signal (docs/model.md, "Trajectories"): each coordinate of q = [x, y, z, alpha, beta] follows
# q_i(t) = offset_i + amplitude_i sin(omega t + phase_i); units m and rad, omega in rad/s.
/**:
  ros__parameters:
    signal:
      name: fk_motion
      offset: [0.0, 0.0, -0.65, 0.0, 0.0]
      amplitude: [0.14, 0.14, 0.12, 0.0, 0.0]
      phase: [0.0, 1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
      omega: 6.283185307179586
