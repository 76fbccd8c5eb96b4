# A pocket cut at a constant feed (config/signals/pocket.yaml, pocket.csv) with friction and the cutting
# disturbance of section 5.3, from a pose above the pocket: the tool path's example scenario.
/**:
  ros__parameters:
    scenario:
      name: pocket
      signal: pocket
      friction: true
      disturbance: true
      initial_pose: [0.0, 0.0, -0.6, 0.0, 0.0]   # m, m, m, rad, rad
