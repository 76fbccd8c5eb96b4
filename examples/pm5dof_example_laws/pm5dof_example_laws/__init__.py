"""Example pm5dof plug-ins (see README.md): what a user writes to bring their own control law, estimator and
reference signal to the workbench without touching its source."""
