<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_study</name>
  <version>0.1.0</version>
  <description>Studies over many runs: grids over controller, case, speed, seed, gains and model mismatch, run on Dask (a LocalCluster or an existing scheduler), with the spread of the errors over seeds.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_graph</exec_depend>
  <exec_depend>pm5dof_fk</exec_depend>
  <exec_depend>pm5dof_trajectory</exec_depend>
  <exec_depend>pm5dof_loop</exec_depend>
  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>pm5dof_control</exec_depend>
  <exec_depend>pm5dof_bag</exec_depend>
  <exec_depend>pm5dof_bringup</exec_depend>
  <exec_depend>pm5dof_ident</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
