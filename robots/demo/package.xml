<?xml version="1.0"?>
<!-- Makes robots/demo the ROS package "demo_arm", so package://demo_arm/... resolves when this
     folder (or its parent, for a folder named demo_arm) is a package search path. -->
<package format="3">
  <name>demo_arm</name>
  <version>0.1.0</version>
  <description>Demo arm of link_distance_monitor: a 6-joint arm with generated meshes.</description>
  <maintainer email="dev@example.com">link_distance_monitor</maintainer>
  <license>Apache-2.0</license>
</package>
