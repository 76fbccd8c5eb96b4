"""pm5dof_bringup: starting and supervising a run of the node graph."""
