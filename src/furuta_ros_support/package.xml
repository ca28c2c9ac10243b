<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>furuta_ros_support</name>
  <version>0.1.0</version>
  <description>The ROS plumbing the furuta_ws nodes share: the contract's CDR layouts (per message for the loop nodes, per column for bags), SCHED_FIFO scheduling, and the rclpy node helpers (parameter snapshots, contract publishers, the executor loop).</description>
  <maintainer email="furuta-ws@example.org">furuta_ws maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>furuta_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
