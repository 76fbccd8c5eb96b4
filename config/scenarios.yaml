# Experiments: which signal, where the plant starts, and whether friction and disturbance act.
# initial_pose: where the plant starts, at rest (the paper does not say; for section 5.3 we start on the
# leading signal's pose at t = 0, for the positioning run 5 cm above its target: docs/model.md).
/**:
  ros__parameters:
    scenarios:
      # Section 5.3 case 1: friction, no disturbance
      case1:
        signal: control
        friction: true
        disturbance: false
        initial_pose: [0.0, 0.1, -0.55, 0.0, 0.0]
      # Section 5.3 case 2: friction and the cutting disturbance of eq. 35
      case2:
        signal: control
        friction: true
        disturbance: true
        initial_pose: [0.0, 0.1, -0.55, 0.0, 0.0]
      # Section 4 (Figs. 4-5): ideal actuation, joint PD; the positioning starts from the periodic signal's centre
      validation_positioning:
        signal: validation_positioning
        friction: false
        disturbance: false
        initial_pose: [0.0, 0.0, -0.6, 0.0, 0.0]
      validation_periodic:
        signal: validation_periodic
        friction: false
        disturbance: false
        initial_pose: [0.0, 0.0, -0.6, 0.0, 0.0]
