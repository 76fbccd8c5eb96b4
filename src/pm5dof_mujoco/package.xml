<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_mujoco</name>
  <version>0.1.0</version>
  <description>The SPR-4SPU mechanism as an MJCF model generated from config/mechanism.yaml, and the validation of the Lagrangian model against MuJoCo (the paper's section 4 ADAMS check).</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>pm5dof_control</exec_depend>
  <exec_depend>pm5dof_trajectory</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- mujoco: from PyPI (pip install mujoco), pinned in requirements.txt; no rosdep key -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
