# The simulated plant: friction, the cutting disturbance and the integrator (section 5.3, docs/model.md).
# ROS 2 params file: the keys are the parameters the nodes declare (friction.coulomb, ...).
/**:
  ros__parameters:
    friction:
      # Per limb Ff_i = coulomb tanh(Ldot_i / smoothing_velocity) + viscous Ldot_i  (shared decision)
      coulomb: 30.0             # Fc (N)
      viscous: 200.0            # Fv (N s/m)
      smoothing_velocity: 0.01  # vs (m/s)
    integrator:
      sample_period: 0.001      # control sample (s); the command and disturbance are held over it
      force_limit: 20000.0      # |F_i| above this is refused by the plant, and by the pre-flight check (N)
/**/plant:
  ros__parameters:
    plant: lagrangian           # the physics (scripts/run.sh --plant): lagrangian, the paper's model; mujoco
    disturbance:
      # Eq. 35: N = [U(-a, a), U(-a, a), U(-a, a), 0, 0], drawn anew every sample and held
      amplitude: [500.0, 500.0, 500.0, 0.0, 0.0]   # N, N, N, N m, N m
      seed: 1
    integrator:
      substeps: 4               # classical RK4 steps per sample (4: 1e-9 m against 1/16 of the step, docs/model.md)
    # What the legs' sensors report and how the drives act (pm5dof_plant/hardware.py). Ideal here, as the paper:
    # exact lengths and rates, each force at once; config/scenarios/machine.yaml has a real machine's values.
    sensors:
      resolution: 0.0           # encoder count: reported lengths are whole counts of it (m; 0: exact)
      noise: 0.0                # standard deviation of white noise on the lengths (m)
      rate: exact               # exact | sensor (a velocity sensor, rate_noise) | difference (of the reported lengths)
      rate_noise: 0.0           # rate: sensor: standard deviation of the rates' noise (m/s)
      rate_filter: 0.0          # rate: difference: first-order low-pass cut-off (Hz; 0: none)
      delay: 0                  # whole samples between a measurement and its report
      seed: 11                  # the sensor noise's own seed
    actuators:
      delay: 0                  # whole samples between a command and the sample it acts in (computation delay)
      bandwidth: 0.0            # the drives' force bandwidth, a first-order lag (Hz; 0: the force acts at once)
