# The paper's leading signals (docs/model.md, "Trajectories"). Each coordinate of q = [x, y, z, alpha, beta]
# follows q_i(t) = offset_i + amplitude_i sin(omega t + phase_i); units m and rad, omega in rad/s.
# The trajectory node picks one by its parameter `signal` and may override `omega`.
/**:
  ros__parameters:
    signals:
      # Section 4, Fig. 4a: positioning to [0, 0, -0.55, 0, 0]
      validation_positioning:
        offset: [0.0, 0.0, -0.55, 0.0, 0.0]
        amplitude: [0.0, 0.0, 0.0, 0.0, 0.0]
        phase: [0.0, 0.0, 0.0, 0.0, 0.0]
        omega: 0.0
      # Section 4, Fig. 4b: z = -0.6 + 0.05 sin(pi t / 2)
      validation_periodic:
        offset: [0.0, 0.0, -0.6, 0.0, 0.0]
        amplitude: [0.0, 0.0, 0.05, 0.0, 0.0]
        phase: [0.0, 0.0, 0.0, 0.0, 0.0]
        omega: 1.5707963267948966
      # Section 5.3: x = 0.1 sin wt, y = 0.1 cos wt, z = -0.65 + 0.1 cos wt, alpha = beta = pi/10 sin wt
      control:
        offset: [0.0, 0.0, -0.65, 0.0, 0.0]
        amplitude: [0.1, 0.1, 0.1, 0.3141592653589793, 0.3141592653589793]
        phase: [0.0, 1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
        omega: 6.283185307179586
      # Section 5.1, Fig. 8: x = 0.14 sin wt, y = 0.14 cos wt, z = -0.65 + 0.12 cos wt, alpha = beta = 0
      fk_motion:
        offset: [0.0, 0.0, -0.65, 0.0, 0.0]
        amplitude: [0.14, 0.14, 0.12, 0.0, 0.0]
        phase: [0.0, 1.5707963267948966, 1.5707963267948966, 0.0, 0.0]
        omega: 6.283185307179586
