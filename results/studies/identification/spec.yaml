# Identification as a study (BIRDy's benchmark form: the error against the ground truth over Monte Carlo runs): a
# machine that is not Table 1 (the tool 21 kg, its CoM 6 cm high, harder friction: examples/identification/
# machine.yaml's values) identified from 20 s (5 periods) of the identification scenario under joint PD, with the
# cutting disturbance acting (so the seed matters and the loop's feedback carries it into the motion), by each
# estimator, over 10 seeds and three kinds of legs' sensors (ideal, 20 um of noise, the machine scenario's); each
# model checked on 4 s of case 1.
#   scripts/pm5dof-study studies/identification.yaml      (results/studies/identification/)
study:
  name: identification
  duration: 20.0
  settle: 1.0
  identify: {validate: case1, validate_duration: 4.0, estimators: [ols, wls, iv]}
grid:
  controller: pd
  case: identification
  seed: {from: 1, count: 10}
  hardware: [ideal, noise_20um, machine]
  mismatch: machine_cutting
mismatches:
  machine_cutting:
    plant: {mechanism.m3: 21.0, mechanism.e3: 0.2, mechanism.Ixx: 0.55, mechanism.Iyy: 0.12,
            friction.coulomb: 45.0, friction.viscous: 260.0, scenario.disturbance: true}
hardware:
  noise_20um: {sensors.noise: 2.0e-5}
  machine: {sensors.resolution: 1.0e-6, sensors.noise: 5.0e-7, sensors.rate: difference, sensors.rate_filter: 500.0,
            sensors.delay: 1, actuators.delay: 1, actuators.bandwidth: 200.0}
