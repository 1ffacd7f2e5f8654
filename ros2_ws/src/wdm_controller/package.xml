<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wdm_controller</name>
  <version>0.1.0</version>
  <description>The WDM adaptive controller node (adaptive_controller).</description>
  <maintainer email="wdm-rig@example.com">WDM rig team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>wdm_msgs</exec_depend>
  <exec_depend>wdm_ros</exec_depend>
  <exec_depend>wdm_core</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>wdm_plant_sim</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
