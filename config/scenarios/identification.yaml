# A run to identify the machine from (docs/identification.md): the excitation trajectory of
# config/signals/identification.yaml for 10 periods, with friction (identified with
# the rest) and without the cutting disturbance (a machine is identified in the air). Written by
#   scripts/pm5dof-identify design --starts 4 --iterations 100
/**:
  ros__parameters:
    scenario:
      name: identification
      signal: identification
      friction: true
      disturbance: false
      initial_pose: [0.13205774055547773, 0.13433723105085915, -0.7813462896297063, -0.2221303667827911, 0.033728747983453114]   # the series' start (m, m, m, rad, rad)
      duration: 40.0   # s: 10 periods
