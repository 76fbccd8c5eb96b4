# The machine's model, identified from its recordings by
#   scripts/pm5dof-identify results/identification/runs/ideal_fit --out results/identification/identified_ideal.yaml --validate results/identification/runs/ideal_check --report results/identification/report_ideal
# on 2026-12-22: estimator iv, friction shared, 3940 samples, condition number 33.4.
# Runs fitted (each with the latency found between its forces and its motion): results/identification/runs/ideal_fit (0 samples)
# For the controller's model only (scripts/run.sh --params-file THIS_FILE: the plant stays the machine).
# The base parameters fitted (value +- one standard deviation):
#   m1e1     = 2.16923 +- 0.00031
#   J1 + J2  = 4.5981 +- 0.00049
#   m2       = 5.75961 +- 0.0004
#   m2e2     = 4.31712 +- 0.00036
#   m3       = 20.9799 +- 0.0021
#   MZ3      = 1.25792 +- 0.00026
#   XX3      = 0.624868 +- 0.00011
#   YY3      = 0.194947 +- 0.0001
#   ZZ3      = 0.418765 +- 7.5e-05
#   Fc       = 44.9871 +- 0.0011
#   Fv       = 260.022 +- 0.0027
# On results/identification/runs/ideal_check (not fitted), relative RMS force error per leg: identified 0.000331, 0.000585, 0.000703, 0.000495, 0.000396; nominal 0.255, 0.273, 0.255, 0.235, 0.227
# Not identifiable from forces, kept at the nominal model's: e1 (m1 follows from m1 e1), the split of J1 + J2 (Jc1 kept), the geometry.
/**/controller:
  ros__parameters:
    mechanism:
      m1: 34.432254813717705   # +- 0.005
      m2: 5.759605291540879   # +- 0.0004
      e2: 0.7495509212792667   # +- 7.9e-05
      Jc1: 0.145   # +- 0
      Jc2: 1.0805369404118879   # +- 0.00024
      m3: 20.9798889896239   # +- 0.0021
      e3: 0.19986185492942293   # +- 2.3e-05
      Ixx: 0.5494442723186883   # +- 9.8e-05
      Iyy: 0.11952376627723413   # +- 8.2e-05
      Izz: 0.4187648038015659   # +- 7.5e-05
    friction:
      coulomb: 44.9871157082259   # +- 0.0011
      viscous: 260.02208391509635   # +- 0.0027
