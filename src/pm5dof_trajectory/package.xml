<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_trajectory</name>
  <version>0.1.0</version>
  <description>The leading signals of Guo et al. 2023 and the trajectory node.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>pm5dof_msgs</depend>
  <exec_depend>pm5dof_graph</exec_depend>
  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- toppra (the feed planner's TOPP-RA) is not a rosdep key: pip, requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
