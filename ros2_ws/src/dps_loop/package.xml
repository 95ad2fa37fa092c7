<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dps_loop</name>
  <version>0.1.0</version>
  <description>The in-memory twin of the DPS suite's ROS graph: scenarios, loop stages and the closed loop run_core (no ROS).</description>
  <maintainer email="dps-maintainers@example.com">DPS suite maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>dps_common</exec_depend>
  <exec_depend>dps_sim</exec_depend>
  <exec_depend>dps_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
