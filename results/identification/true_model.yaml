# The machine's true values, for the controller (examples/identification/machine.yaml's)
# A machine that is not Table 1: the workbench's plant for the identification example (docs/identification.md).
# Its tool is heavier than the drawing and sits higher, its legs rub harder; the controller is not told (this file
# has only the plant's section: the controller keeps config/'s model until it is given an identified one).
#   scripts/run.sh --scenario identification --params-file examples/identification/machine.yaml
/**/controller:
  ros__parameters:
    mechanism:
      m3: 21.0          # kg (Table 1: 15): a heavier tool and spindle
      e3: 0.2           # its CoM 6 cm above o' (Table 1's model: 0)
      Ixx: 0.55         # kg m^2 (0.419)
      Iyy: 0.12         # kg m^2 (0.088)
    friction:
      coulomb: 45.0     # N (30)
      viscous: 260.0    # N s/m (200)
