# Monte Carlo over the cutting disturbance (eq. 35): does the paper's ordering of its three controllers (Figs. 11-12:
# computed torque < feedforward < joint PD) hold over realisations, and with what spread?
#   scripts/pm5dof-study studies/monte_carlo.yaml        (results/studies/monte_carlo/)
# Case 2 (friction and the disturbance) over 50 seeds; case 1 has no disturbance, so its seed changes nothing:
# one run per controller. Section 5.3's signal (omega = 2 pi), Kp = 20000, Kv = 400, the DNN estimator
# (config/'s defaults), 10 s as the paper's runs.
study:
  name: monte_carlo
  duration: 10.0
  settle: 1.0
grid:
  - controller: [pd, feedforward, computed_torque]
    case: case2
    seed: {from: 1, count: 50}
  - controller: [pd, feedforward, computed_torque]
    case: case1
