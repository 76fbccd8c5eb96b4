# The machine's model, identified from its recordings by
#   scripts/pm5dof-identify results/identification/runs/ideal_fit --out results/identification/identified_ideal.yaml --validate results/identification/runs/ideal_check --report results/identification/report_ideal
# on 2026-12-22: estimator iv, friction shared, 3940 samples, condition number 33.4.
# Runs fitted (each with the latency found between its forces and its motion): results/identification/runs/ideal_fit (0 samples)
# For the controller's model only (scripts/run.sh --params-file THIS_FILE: the plant stays the machine).
# The base parameters fitted (value +- one standard deviation):
#   m1e1     = 2.17007 +- 3.4e-05
#   J1 + J2  = 4.59862 +- 4.9e-05
#   m2       = 5.75595 +- 3.8e-05
#   m2e2     = 4.31708 +- 3.6e-05
#   m3       = 21.0012 +- 0.00018
#   MZ3      = 1.26014 +- 2.1e-05
#   XX3      = 0.625662 +- 8.5e-06
#   YY3      = 0.195747 +- 8.8e-06
#   ZZ3      = 0.419005 +- 6.9e-06
#   Fc       = 44.9971 +- 9e-05
#   Fv       = 260.007 +- 0.00034
# On results/identification/runs/ideal_check (not fitted), relative RMS force error per leg: identified 9.37e-05, 0.000252, 0.000304, 0.000308, 0.00017; nominal 0.255, 0.273, 0.256, 0.235, 0.227
# Not identifiable from forces, kept at the nominal model's: e1 (m1 follows from m1 e1), the split of J1 + J2 (Jc1 kept), the geometry.
/**/controller:
  ros__parameters:
    mechanism:
      m1: 34.44557352829463   # +- 0.00053
      m2: 5.755951349885133   # +- 3.8e-05
      e2: 0.7500205819158986   # +- 7.3e-06
      Jc1: 0.145   # +- 0
      Jc2: 1.0790093145177013   # +- 2.2e-05
      m3: 21.00123078372806   # +- 0.00018
      e3: 0.2000109892945642   # +- 1.8e-06
      Ixx: 0.5500493101457714   # +- 7.3e-06
      Iyy: 0.12013389255623874   # +- 7.6e-06
      Izz: 0.41900522195211753   # +- 6.9e-06
    friction:
      coulomb: 44.99705595070458   # +- 9e-05
      viscous: 260.0071415666296   # +- 0.00034
