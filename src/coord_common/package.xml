<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>coord_common</name>
  <version>0.1.0</version>
  <description>Shared ROS-free core: SE(3) helpers, the scenario schema, object and arm models, the arm law (44)-(46), load distribution, trajectories.</description>
  <maintainer email="maintainers@coord-control.invalid">coord-control maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-quadprog</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
