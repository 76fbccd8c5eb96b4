<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_bringup</name>
  <version>0.1.0</version>
  <description>Starts, supervises and stops a pm5dof run: the five nodes as separate processes, the bag, the summary.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_graph</exec_depend>
  <exec_depend>pm5dof_loop</exec_depend>
  <exec_depend>pm5dof_view</exec_depend>
  <exec_depend>pm5dof_mujoco</exec_depend>
  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>pm5dof_fk</exec_depend>
  <exec_depend>pm5dof_control</exec_depend>
  <exec_depend>pm5dof_trajectory</exec_depend>
  <exec_depend>pm5dof_bag</exec_depend>
  <exec_depend>pm5dof_ident</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
