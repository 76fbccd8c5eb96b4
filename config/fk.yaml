# The forward-kinematics node (section 5.1; docs/fk.md): which estimator closes the loop of eq. 33.
# ROS 2 params file: the keys are the fk node's parameters.
/**/fk:
  ros__parameters:
    method: dnn          # dnn (the paper's network) | newton | hybrid (the exact baselines)
    fallback: true       # dnn: a sample the network flags as outside its region is solved by Newton's method
    tolerance: 1.0e-05   # newton and the dnn's fallback: stop when the step is below this (m, rad), as the paper
    mirror: true         # dnn, hybrid: average the network on the legs and their mirror image; false: one pass
    model: ""            # dnn, hybrid: a model file; empty: the shipped one (src/pm5dof_fk/pm5dof_fk/models/)
