# Section 4, Fig. 4a: positioning to [0, 0, -0.55, 0, 0].
# A leading signal (docs/model.md, "Trajectories"): each coordinate of q = [x, y, z, alpha, beta] follows
# q_i(t) = offset_i + amplitude_i sin(omega t + phase_i); units m and rad, omega in rad/s.
/**:
  ros__parameters:
    signal:
      name: validation_positioning
      offset: [0.0, 0.0, -0.55, 0.0, 0.0]
      amplitude: [0.0, 0.0, 0.0, 0.0, 0.0]
      phase: [0.0, 0.0, 0.0, 0.0, 0.0]
      omega: 0.0
