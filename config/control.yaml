# The controllers of section 5 (eqs. 32-34), running at the plant's sample period.
# ROS 2 params file: the keys are the controller node's parameters.
/**/controller:
  ros__parameters:
    controller: computed_torque   # pd | feedforward | computed_torque (settable at runtime)
    kp: 20000.0                   # Kp: joint (N/m) for pd and feedforward, task (1/s^2) for computed torque
    kv: 400.0                     # Kv: joint (N s/m) for pd and feedforward, task (1/s) for computed torque
    friction_compensation: true   # add the friction model at the measured Ldot (eqs. 33-34)
    switches: ""                  # scheduled switches "TIME:LAW,..." in s of simulated time, e.g. "5.0:feedforward"
