<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wdm_experiments</name>
  <version>0.1.0</version>
  <description>The WDM rig's experiments: their configurations, the batch runner CLI (wdm_batch), the robustness matrix, the open-loop excitation node, model fitting (validate_model) and the experiment runner (nodes started by the wdm_ros supervisor).</description>
  <maintainer email="wdm-rig@example.com">WDM rig team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>wdm_msgs</exec_depend>
  <exec_depend>wdm_ros</exec_depend>
  <exec_depend>wdm_core</exec_depend>
  <exec_depend>wdm_bags</exec_depend>
  <exec_depend>wdm_plant_sim</exec_depend>
  <exec_depend>wdm_controller</exec_depend>
  <exec_depend>wdm_hw_bridge</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
