# Case 2 (friction and the cutting disturbance, section 5.3) on a machine as it is measured and driven:
# encoders, noise, rates by differencing, a sample's delay each way and drives of finite bandwidth
# (pm5dof_plant/hardware.py). Where each value comes from:
#   resolution 1 um: the counts of the linear scales and screw encoders of machine-tool axes are 0.01-1 um; 1 um
#     is the coarse end of that range (and the issue's own example);
#   noise 0.5 um: half a count of jitter, from the vibration of a machining cell;
#   rates by difference at 1 kHz, low-passed at 500 Hz: what a drive without a velocity sensor reports (a 1 um
#     count differenced over 1 ms is a 1 mm/s step; the filter smooths it, at ~0.3 ms of group delay; at 200 Hz
#     with the delays and drives below, computed torque with the paper's gains loses stability: docs/results.md);
#   sensor delay 1 sample, actuator delay 1 sample: a fieldbus controller (EtherCAT's cyclic exchange) reads the
#     positions latched in the cycle before and its command acts in the cycle after;
#   bandwidth 200 Hz: the leg's force through the motor, screw and nut; servo drives' current loops close at
#     1-2 kHz, and each outer loop is 5-10 times slower than the one inside it (motioncontroltips.com, "FAQ: What
#     are servo motor current, velocity and position loops and bandwidths?").
/**:
  ros__parameters:
    scenario:
      name: machine
      signal: control
      friction: true
      disturbance: true
      initial_pose: [0.0, 0.1, -0.55, 0.0, 0.0]   # case 2's (m, m, m, rad, rad)
/**/plant:
  ros__parameters:
    sensors:
      resolution: 1.0e-06
      noise: 5.0e-07
      rate: difference
      rate_filter: 500.0
      delay: 1
    actuators:
      delay: 1
      bandwidth: 200.0
