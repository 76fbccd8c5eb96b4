# The example part program (part.ngc: a pocket and a tilted chamfer), its feed planned within the machine's limits
# (the signal kind part_program, src/pm5dof_trajectory/part_program.py; the limits' defaults and where they come
# from: scripts/run.sh --list-laws, or feed_planner.py).
/**:
  ros__parameters:
    signal:
      name: part
      kind: part_program
      path: part.ngc           # relative: in config/signals/
      work_offset: [0.0, 0.0, 0.0, 0.0, 0.0]   # the part's frame is the base frame
