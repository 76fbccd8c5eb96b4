# Hold the scenario's initial pose and take jobs for as long as the run lasts: scripts/run.sh --signal hold
# --duration 600, then scripts/pm5dof-job send config/signals/part.ngc (src/pm5dof_trajectory/hold.py, jobs.py).
/**:
  ros__parameters:
    signal:
      name: hold
      kind: hold
