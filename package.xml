<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>link_distance_monitor</name>
  <version>0.1.0</version>
  <description>
    Exact minimum distances between robot links (convex hulls, QLDPA), published as
    link_distance_monitor/PairDistanceArray with markers and diagnostics, plus a
    QueryDistances service. The node is written in Rust (pure-Rust DDS); building it needs
    cargo on PATH.
  </description>
  <maintainer email="dev@example.com">link_distance_monitor</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <!-- cargo itself is not a rosdep key: install Rust with rustup (see docs/ros_workspace.md). -->

  <!-- Our messages use std_msgs/Header and geometry_msgs/Point, Vector3, Pose. -->
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <!-- Published by the node (markers, diagnostics): needed by consumers of those topics. -->
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Optional: the launch file starts it only with start_robot_state_publisher:=true. -->
  <exec_depend>robot_state_publisher</exec_depend>

  <!-- Tests are the Rust suite (`colcon test` runs `cargo test` through ctest): no ROS test deps. -->

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
