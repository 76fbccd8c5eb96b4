# A machining-like tool path: the pocket of pocket.csv at a constant feed of 50 mm/s (3 m/min),
# approached from the scenario's initial pose; the signal kind tool_path (src/pm5dof_trajectory/tool_path.py).
/**:
  ros__parameters:
    signal:
      name: pocket
      kind: tool_path
      path: pocket.csv     # relative: in config/signals/
      feed: 0.05           # m/s along the path
      angular_feed: 0.5    # rad/s, the fastest turn of alpha or beta
      spacing: 0.002       # m: longer stretches are divided evenly, so that they stay straight (the feed within
                           # 0.1 % mid-side: tests/plugins/test_plugins.py)
