<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wdm_foxglove</name>
  <version>0.1.0</version>
  <description>Live view of the WDM rig in Foxglove: a Foxglove WebSocket server (foxglove-sdk) forwarding the rig's topics as raw CDR with their ros2msg definitions; a Foxglove layout.</description>
  <maintainer email="wdm-rig@example.com">WDM rig team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>wdm_ros</exec_depend>
  <exec_depend>wdm_bags</exec_depend>
  <exec_depend>wdm_core</exec_depend>
  <exec_depend>wdm_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
