# Model mismatch: what the model-based laws lose when the machine is not their model. The mismatch is on the
# plant's side (the real machine differs; the controller keeps config/'s model) or on the controller's (its
# friction model). Case 2 over 10 disturbance seeds, section 5.3's signal, 5 s runs.
#   scripts/pm5dof-study studies/mismatch.yaml           (results/studies/mismatch/)
# e3 is the end-effector's CoM offset as a fraction of H = 0.3 m (docs/model.md): + 0.0667 is 2 cm higher.
study:
  name: mismatch
  duration: 5.0
  settle: 1.0
grid:
  controller: [pd, feedforward, computed_torque]
  case: case2
  seed: {from: 1, count: 10}
  mismatch: [none, tool_10, tool_20, tool_50, com_2cm, friction_half, friction_unmodelled]
mismatches:
  tool_10: {plant: {mechanism.m3: {scale: 1.1}}}          # the tool 10 % heavier than modelled
  tool_20: {plant: {mechanism.m3: {scale: 1.2}}}
  tool_50: {plant: {mechanism.m3: {scale: 1.5}}}
  com_2cm: {plant: {mechanism.e3: {add: 0.0667}}}         # its centre of mass 2 cm higher along the tool axis
  friction_half:                                          # the controller's friction model at half the real one
    controller: {friction.coulomb: {scale: 0.5}, friction.viscous: {scale: 0.5}}
  friction_unmodelled: {controller: {friction_compensation: false}}   # no friction compensation at all
