<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvm_correction</name>
  <version>0.1.0</version>
  <description>
    Automatic correction of the program trajectory of a manipulator mounted on a
    hovering underwater vehicle (after Filaretov and Konoplin, 2015): navigation
    and gyro simulator, trajectory generator, correction, inverse kinematics and
    actuator/arm plant nodes, with MCAP recording, replay and reports.
  </description>
  <maintainer email="maintainers@uvm-correction.invalid">uvm_correction maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every ROS package and Python module that uvm_correction/ imports, as rosdep keys;
       test/test_manifest.py compares them with the imports. Keys marked "local" are not in
       rosdep's public sources: rosdep/uvm_correction.yaml defines them (docs/dependencies.md). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rmw_fastrtps_cpp</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>eigenpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>  <!-- local -->
  <exec_depend>python3-mujoco-core-pip</exec_depend>  <!-- local -->
  <exec_depend>python3-distributed</exec_depend>  <!-- local -->
  <exec_depend>python3-threadpoolctl</exec_depend>  <!-- local -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
