<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>The interface definitions of ROS 2 Jazzy's tf2_msgs (ros2/geometry2), field for field, for an
    environment whose ROS 2 comes without them (the PyPI ros-jazzy-* wheels). scripts/setup.sh builds it
    into the project's venv; a workspace with ROS 2's own tf2_msgs never builds it (colcon.pkg does not
    list it).</description>
  <maintainer email="mav-replan@example.org">mav_replan_ros developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
