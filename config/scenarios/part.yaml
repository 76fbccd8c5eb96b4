# The example part program (config/signals/part.ngc, part.yaml) machined with friction and the cutting disturbance
# of section 5.3, from a pose above the part: scripts/run.sh --scenario part
/**:
  ros__parameters:
    scenario:
      name: part
      signal: part
      friction: true
      disturbance: true
      initial_pose: [0.0, 0.0, -0.6, 0.0, 0.0]   # m, m, m, rad, rad
