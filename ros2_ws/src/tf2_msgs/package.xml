<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!--
  tf2_msgs: the message definitions of upstream ros2/geometry2 (branch jazzy, tf2_msgs/msg),
  built here only for the pip-wheel path, which has no tf2_msgs wheel (README.md).

  Copyright (c) 2008, Willow Garage, Inc.
  All rights reserved.
  Licensed under the BSD 3-Clause License; the full notice is in LICENSE beside this file.
-->
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>tf2_msgs from ros2/geometry2 (jazzy): TFMessage and TF2Error only, for the pip-wheel path.</description>

  <maintainer email="dev@gail-footstep.example">GAIL footstep developers</maintainer>
  <license>BSD-3-Clause</license>
  <url type="website">https://github.com/ros2/geometry2</url>
  <author>Eitan Marder-Eppstein</author>
  <author email="tfoote@osrfoundation.org">Tully Foote</author>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
