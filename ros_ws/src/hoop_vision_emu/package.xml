<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoop_vision_emu</name>
  <version>0.1.0</version>
  <description>Vision emulator node of the robotic hula-hoop: turns the simulator's ground-truth hoop pose into noisy 50 Hz pose estimates.</description>
  <maintainer email="dev@hoop-robotics.org">Hoop team</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>hoop_core</exec_depend>
  <!-- hoop_control.msg_conv / node_support: the graph's shared message conversion and node support -->
  <exec_depend>hoop_graph</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
