# Section 5.3 case 1: friction, no disturbance.
# A scenario: where the plant starts (at rest), whether friction and disturbance act, and which signal it plays
# (config/signals/<signal>.yaml, added after this file). initial_pose: the paper does not say; for section 5.3 we
# start on the leading signal's pose at t = 0, for the positioning run 5 cm above its target (docs/model.md).
/**:
  ros__parameters:
    scenario:
      name: case1
      signal: control
      friction: true
      disturbance: false
      initial_pose: [0.0, 0.1, -0.55, 0.0, 0.0]   # m, m, m, rad, rad
