<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_graph</name>
  <version>0.1.0</version>
  <description>The plumbing of the pm5dof node graph, and nothing of the model: the topic table and QoS, the CDR codec, the base node with its parameters, the start handshake, the spin loop, the params-file loader, ROS domain reservation and the supervisor that starts a run's nodes.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>domain_coordinator</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
