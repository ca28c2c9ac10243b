<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>furuta_bench</name>
  <version>0.1.0</version>
  <description>Test cycles, recording, replay and offline scoring of friction-compensation experiments, and the furuta command-line tool.</description>
  <maintainer email="furuta-ws@example.org">furuta_ws maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>furuta_interfaces</exec_depend>
  <exec_depend>furuta_ros_support</exec_depend>
  <exec_depend>furuta_controller</exec_depend>
  <exec_depend>furuta_plant_sim</exec_depend>
  <exec_depend>furuta_friction</exec_depend>
  <exec_depend>furuta_hw_bridge</exec_depend>
  <!-- the launch files (share/furuta_bench/launch) on a stock Jazzy -->
  <exec_depend>ros2launch</exec_depend>
  <!-- the URDF shown from /joint_states (share/furuta_bench/urdf), behind the launch files' robot_state_publisher:=true -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
