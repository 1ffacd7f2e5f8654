<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wdm_hw_bridge</name>
  <version>0.1.0</version>
  <description>Hardware bridge for the wind-driven pitch manipulator: quadrature encoder and servo PWM
    (sysfs counter/PWM or a serial microcontroller board), with watchdog, limits, e-stop, encoder fault
    detection and zeroing; plus an emulator of both device interfaces driven by the wdm_core plant.</description>
  <maintainer email="wdm-team@example.com">WDM team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>wdm_msgs</exec_depend>
  <exec_depend>wdm_ros</exec_depend>
  <exec_depend>wdm_core</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
