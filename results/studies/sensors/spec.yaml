# The machine as it is measured and driven (issue 34): which law degrades first when the legs are measured by
# encoders with noise and differenced rates, with a sample's delay, and driven through drives of finite bandwidth,
# and does computed torque with the network keep its lead?
#   scripts/pm5dof-study studies/sensors.yaml        (results/studies/sensors/)
# Case 2 (friction and the disturbance), section 5.3's signal, the paper's gains and the DNN estimator (config/'s
# defaults), 4 s per point (the error from 1 s on), 5 seeds of the disturbance. Each hardware changes one thing at
# two levels, then all of them at once (machine: config/scenarios/machine.yaml's values; machine_200hz: the same
# with the rate filter at 200 Hz).
study:
  name: sensors
  duration: 4.0
  settle: 1.0
grid:
  controller: [pd, feedforward, computed_torque]
  case: case2
  seed: {from: 1, count: 5}
  hardware: [ideal, encoder_1um, encoder_10um, noise_5um, difference_500hz, difference_200hz, sensor_delay_1,
             sensor_delay_2, actuator_delay_1, drive_200hz, drive_50hz, machine, machine_200hz]
hardware:
  encoder_1um: {sensors.resolution: 1.0e-6}
  encoder_10um: {sensors.resolution: 1.0e-5}
  noise_5um: {sensors.noise: 5.0e-6}
  difference_500hz: {sensors.rate: difference, sensors.rate_filter: 500.0}
  difference_200hz: {sensors.rate: difference, sensors.rate_filter: 200.0}
  sensor_delay_1: {sensors.delay: 1}
  sensor_delay_2: {sensors.delay: 2}
  actuator_delay_1: {actuators.delay: 1}
  drive_200hz: {actuators.bandwidth: 200.0}
  drive_50hz: {actuators.bandwidth: 50.0}
  machine: {sensors.resolution: 1.0e-6, sensors.noise: 5.0e-7, sensors.rate: difference, sensors.rate_filter: 500.0,
            sensors.delay: 1, actuators.delay: 1, actuators.bandwidth: 200.0}
  machine_200hz: {sensors.resolution: 1.0e-6, sensors.noise: 5.0e-7, sensors.rate: difference,
                  sensors.rate_filter: 200.0, sensors.delay: 1, actuators.delay: 1, actuators.bandwidth: 200.0}
