<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wdm_plant_sim</name>
  <version>0.1.0</version>
  <description>Plant simulator node of the wind-driven pitch manipulator: integrates Eq. (2) with the servo and encoder models, real time or lockstep on /clock.</description>
  <maintainer email="wdm-rig@example.com">WDM rig team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>wdm_msgs</exec_depend>
  <exec_depend>wdm_core</exec_depend>
  <exec_depend>wdm_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
