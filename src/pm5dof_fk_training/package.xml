<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pm5dof_fk_training</name>
  <version>0.1.0</version>
  <description>Training the forward-kinematics network of section 5.1 with torch (Adam, Levenberg-Marquardt, full-batch Levenberg-Marquardt by preconditioned CG, tail weights), and the benchmarks of the research around it. Not needed to run the graph.</description>
  <maintainer email="maintainers@pm5dof.org">pm5dof maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pm5dof_fk</exec_depend>
  <exec_depend>pm5dof_plant</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- torch: from PyPI (pip install torch) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
