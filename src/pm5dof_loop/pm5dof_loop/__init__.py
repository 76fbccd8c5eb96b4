"""The plain closed loop: the graph's lockstep computation in one Python loop, built from the same steps the nodes
run (``pm5dof_plant.step``, ``pm5dof_control.step``) and the same factories (``simulation``), with a run's options
as the launcher takes them (``choices``). It sits above the packages it assembles, as the launcher does."""
