<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_ident</name>
  <version>0.1.0</version>
  <description>Dynamic identification of the mechanism from its recordings: the regressor of the leg forces in the parameters the Lagrangian is linear in and the friction coefficients, their base parameters, an excitation trajectory, and least-squares estimators from bags.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_graph</exec_depend>
  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>pm5dof_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
