# The SPR-4SPU 5-DoF parallel mechanism of Guo et al., Machines 2023, 11, 195.
# ROS 2 params-file form: every pm5dof node and library reads these values from here.
# Units SI (m, kg, kg m^2, rad, m/s^2). Conventions and errata: docs/model.md.
/**:
  ros__parameters:
    mechanism:
      # Table 1, geometry
      l_total: 1.5      # screw length; a leg longer than this is out of stroke (m)
      H: 0.3            # |o'p'|, height of the platform points P4, P5 above o' (m)
      R1: 0.6           # radius of the base points B_i (m)
      R2: 0.065         # radius of the platform points P_i (m)
      e1: 0.063         # sleeve CoM behind the base joint B_i (m)
      e2: 0.75          # screw CoM from its platform end P_i (m)
      # Table 1, masses and inertias
      m1: 34.443        # sleeve mass (kg)
      m2: 5.756         # screw mass (kg)
      m3: 15.0          # end-effector mass (kg)
      Jc1: 0.145        # sleeve inertia about its CoM, perpendicular to the limb (kg m^2)
      Jc2: 1.079        # screw inertia about its CoM, perpendicular to the limb (kg m^2)
      Ixx: 0.419        # end-effector principal inertias, body frame (kg m^2)
      Iyy: 0.088
      Izz: 0.419
      # Not in Table 1 (shared decision, docs/model.md): CoM of the end-effector at T + e3 R [0, 0, H]
      e3: 0.0
      g: 9.8            # gravitational acceleration, as in the paper (m/s^2)
    limits:
      # Table 2: the region of the DNN data and of the trajectories the tools accept
      x: [-0.15, 0.15]          # m
      y: [-0.15, 0.15]          # m
      z: [-0.8, -0.5]           # m
      alpha: [-0.3490658503988659, 0.3490658503988659]   # rad, +-pi/9
      beta: [-0.3490658503988659, 0.3490658503988659]    # rad, +-pi/9
      # Leg stroke: no leg longer than l_total (the screw), none shorter than leg_length_min (our decision:
      # the Table 2 region needs legs from 0.53 m to 0.98 m; see docs/model.md)
      leg_length_min: 0.4       # m
      # Conditioning of W = dL/dq: the Table 2 region has cond(W) from about 6 to 80
      max_condition: 200.0
