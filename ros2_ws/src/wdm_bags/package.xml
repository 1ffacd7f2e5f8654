<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wdm_bags</name>
  <version>0.1.0</version>
  <description>Record the WDM rig's topics to rosbag2/MCAP bags, replay them, recover killed recordings, what-if replay, offline comparison and model validation.</description>
  <maintainer email="wdm-rig@example.com">WDM rig team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>wdm_msgs</exec_depend>
  <exec_depend>wdm_ros</exec_depend>
  <exec_depend>wdm_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
