# Fig. 14 with seeds: the mean position error after settling against the signal's speed, feedforward against
# computed torque, omega = 2 pi x (1, 1.5, 2, 2.5) rad/s (the sweep of results/sweep/, whose README says why these),
# 3 s runs from t = 1 s on as there, over 10 disturbance seeds in case 2 (case 1 has no disturbance: one run each).
#   scripts/pm5dof-study studies/speed.yaml              (results/studies/speed/)
study:
  name: speed
  duration: 3.0
  settle: 1.0
grid:
  - controller: [feedforward, computed_torque]
    case: case2
    frequency: [1.0, 1.5, 2.0, 2.5]
    seed: {from: 1, count: 10}
  - controller: [feedforward, computed_torque]
    case: case1
    frequency: [1.0, 1.5, 2.0, 2.5]
