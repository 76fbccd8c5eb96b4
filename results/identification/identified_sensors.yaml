# The machine's model, identified from its recordings by
#   scripts/pm5dof-identify results/identification/runs/sensors_fit --out results/identification/identified_sensors.yaml --validate results/identification/runs/sensors_check --report results/identification/report_sensors
# on 2026-12-22: estimator iv, friction shared, 3940 samples, condition number 34.28.
# Runs fitted (each with the latency found between its forces and its motion): results/identification/runs/sensors_fit (2 samples)
# For the controller's model only (scripts/run.sh --params-file THIS_FILE: the plant stays the machine).
# The base parameters fitted (value +- one standard deviation):
#   m1e1     = 2.17762 +- 0.0062
#   J1 + J2  = 4.5782 +- 0.0094
#   m2       = 5.74713 +- 0.0082
#   m2e2     = 4.31924 +- 0.0068
#   m3       = 21.0839 +- 0.044
#   MZ3      = 1.26906 +- 0.0053
#   XX3      = 0.635097 +- 0.0022
#   YY3      = 0.203636 +- 0.002
#   ZZ3      = 0.419801 +- 0.0018
#   Fc       = 44.6738 +- 0.024
#   Fv       = 261.436 +- 0.062
# On results/identification/runs/sensors_check (not fitted), relative RMS force error per leg: identified 0.00798, 0.0148, 0.0139, 0.00681, 0.0105; nominal 0.256, 0.269, 0.254, 0.235, 0.226
# Not identifiable from forces, kept at the nominal model's: e1 (m1 follows from m1 e1), the split of J1 + J2 (Jc1 kept), the geometry.
/**/controller:
  ros__parameters:
    mechanism:
      m1: 34.565472084075125   # +- 0.099
      m2: 5.747128941229486   # +- 0.0082
      e2: 0.7515466257520108   # +- 0.0015
      Jc1: 0.145   # +- 0
      Jc2: 1.0498994481018729   # +- 0.0052
      m3: 21.083917044743348   # +- 0.044
      e3: 0.200636877182249   # +- 0.00046
      Ixx: 0.5587107659328656   # +- 0.0019
      Iyy: 0.12724940655337452   # +- 0.0016
      Izz: 0.4198012176418566   # +- 0.0018
    friction:
      coulomb: 44.67383263433948   # +- 0.024
      viscous: 261.4356693551386   # +- 0.062
