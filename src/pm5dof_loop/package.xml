<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_loop</name>
  <version>0.1.0</version>
  <description>The pm5dof run assembled above its packages: the table of the graph (who implements each node), the plain closed loop without ROS (the nodes' own steps in one Python loop) and a run's options as the launcher takes them.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_graph</exec_depend>
  <exec_depend>pm5dof_bag</exec_depend>
  <exec_depend>pm5dof_view</exec_depend>
  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>pm5dof_fk</exec_depend>
  <exec_depend>pm5dof_trajectory</exec_depend>
  <exec_depend>pm5dof_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
