<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm8r</name>
  <!-- Keep in step with Cargo.toml's version. -->
  <version>0.1.0</version>
  <description>
    ROS 2 node driving a redundant planar arm to a goal while avoiding obstacles
    (TPRR, APF, QP), written in Rust on ros2-client.
  </description>
  <maintainer email="arm8r@users.noreply.github.com">arm8r maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Built by colcon-ros-cargo / cargo-ament-build; every Rust dependency comes from
       crates.io, and the message types are the node's own serde structs, so nothing
       ROS is needed to build. -->
  <buildtool_depend>cargo</buildtool_depend>

  <!-- The message packages whose types the node speaks (for tools and peers). -->
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- launch/arm8r.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
