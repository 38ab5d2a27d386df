<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>para_sim_ros</name>
  <version>0.1.0</version>
  <description>Live airdrop simulation of a stick of parachutists (line-first deployment, inflation-distance inflation, RK4) with Eq. 6 interaction warnings, MCAP recording and playback analysis.</description>
  <maintainer email="dev@para-sim.local">para_sim_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages: every message package the code imports (test/test_package.py compares them) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- Python libraries by their ros/rosdistro rosdep keys -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-pymap3d</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- ... and those rosdistro has no key for, defined by this repo's rosdep.yaml (pip; README: rosdep) -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-lz4-pip</exec_depend>
  <exec_depend>python3-zstandard-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
