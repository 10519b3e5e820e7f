<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bfp_interfaces</name>
  <version>0.1.0</version>
  <description>
    Messages and services of the bfp_force node: calibrated force estimates of
    pipette-aspirated membrane force probes (BFP), the probe stiffness and its
    recomputation. SI units throughout (m, Pa, N, N/m).
  </description>
  <maintainer email="bfp_force@example.org">bfp_force maintainers</maintainer>
  <license>MIT OR Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
