<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoop_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the robotic hula-hoop ROS graph: recorder node and rosbag2-compatible MCAP bag tools (write, read, info, recover).</description>
  <maintainer email="dev@hoop-robotics.org">Hoop team</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- hoop-launch (launch.py, run_data.py): the nodes it starts and the core's metrics -->
  <exec_depend>hoop_core</exec_depend>
  <exec_depend>hoop_graph</exec_depend>
  <exec_depend>hoop_control</exec_depend>
  <exec_depend>hoop_sim</exec_depend>
  <exec_depend>hoop_vision_emu</exec_depend>
  <!-- Python packages without a rosdep key, installed with pip by the project setup:
       mcap (exec), rosbags (test). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
