<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dps_tools</name>
  <version>0.1.0</version>
  <description>The ROS programs of the DPS suite: the MCAP recorder, replay, the run_case supervisor and composed runs.</description>
  <maintainer email="dps-maintainers@example.com">DPS suite maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>dps_common</exec_depend>
  <exec_depend>dps_msgs</exec_depend>
  <exec_depend>dps_sim</exec_depend>
  <exec_depend>dps_control</exec_depend>
  <exec_depend>dps_bag</exec_depend>
  <exec_depend>dps_loop</exec_depend>
  <exec_depend>dps_eval</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
