# Section 4, Fig. 4b: z = -0.6 + 0.05 sin(pi t / 2).
# A leading signal (docs/model.md, "Trajectories"): each coordinate of q = [x, y, z, alpha, beta] follows
# q_i(t) = offset_i + amplitude_i sin(omega t + phase_i); units m and rad, omega in rad/s.
/**:
  ros__parameters:
    signal:
      name: validation_periodic
      offset: [0.0, 0.0, -0.6, 0.0, 0.0]
      amplitude: [0.0, 0.0, 0.05, 0.0, 0.0]
      phase: [0.0, 0.0, 0.0, 0.0, 0.0]
      omega: 1.5707963267948966
