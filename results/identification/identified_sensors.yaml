# The machine's model, identified from its recordings by
#   scripts/pm5dof-identify results/identification/runs/sensors_fit --out results/identification/identified_sensors.yaml --validate results/identification/runs/sensors_check --report results/identification/report_sensors
# on 2026-12-22: estimator iv, friction shared, 3940 samples, condition number 34.27.
# Runs fitted (each with the latency found between its forces and its motion): results/identification/runs/sensors_fit (1 samples)
# For the controller's model only (scripts/run.sh --params-file THIS_FILE: the plant stays the machine).
# The base parameters fitted (value +- one standard deviation):
#   m1e1     = 2.17146 +- 0.00018
#   J1 + J2  = 4.59786 +- 0.00025
#   m2       = 5.75438 +- 0.00027
#   m2e2     = 4.31622 +- 0.00018
#   m3       = 21.0101 +- 0.0013
#   MZ3      = 1.26109 +- 0.00015
#   XX3      = 0.626159 +- 6.1e-05
#   YY3      = 0.196315 +- 6e-05
#   ZZ3      = 0.419262 +- 4.8e-05
#   Fc       = 44.9993 +- 0.00056
#   Fv       = 260.002 +- 0.0026
# On results/identification/runs/sensors_check (not fitted), relative RMS force error per leg: identified 0.000725, 0.000324, 0.000293, 0.00108, 0.000984; nominal 0.254, 0.268, 0.253, 0.235, 0.225
# Not identifiable from forces, kept at the nominal model's: e1 (m1 follows from m1 e1), the split of J1 + J2 (Jc1 kept), the geometry.
/**/controller:
  ros__parameters:
    mechanism:
      m1: 34.46764758885238   # +- 0.0029
      m2: 5.754380115126065   # +- 0.00027
      e2: 0.7500759892562846   # +- 4.1e-05
      Jc1: 0.145   # +- 0
      Jc2: 1.0785598902480356   # +- 0.00015
      m3: 21.010055913133215   # +- 0.0013
      e3: 0.2000771462267952   # +- 1.2e-05
      Ixx: 0.5504641448944345   # +- 4.9e-05
      Iyy: 0.12062076904784282   # +- 5e-05
      Izz: 0.4192618647679092   # +- 4.8e-05
    friction:
      coulomb: 44.999270761206375   # +- 0.00056
      viscous: 260.00248187562494   # +- 0.0026
