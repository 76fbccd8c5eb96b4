# Section 4 (Figs. 4-5): ideal actuation, joint PD; the periodic motion.
# A scenario: where the plant starts (at rest), whether friction and disturbance act, and which signal it plays
# (config/signals/<signal>.yaml, added after this file). initial_pose: the paper does not say; for section 5.3 we
# start on the leading signal's pose at t = 0, for the positioning run 5 cm above its target (docs/model.md).
/**:
  ros__parameters:
    scenario:
      name: validation_periodic
      signal: validation_periodic
      friction: false
      disturbance: false
      initial_pose: [0.0, 0.0, -0.6, 0.0, 0.0]   # m, m, m, rad, rad
