<?xml version="1.0" encoding="UTF-8"?>
<!--
  Starts bfp_force_node with one of the scene files of this folder.

    ros2 launch launch_config/bfp_force.launch.xml                 # BFP pull, the paper's cell
    ros2 launch launch_config/bfp_force.launch.xml params:=launch_config/push_cantilever.yaml
    ros2 launch launch_config/bfp_force.launch.xml params:=launch_config/adhesion.yaml log_level:=debug

  Arguments:
    params     params file (default: bfp_pull.yaml beside this file; a relative
               path is relative to the directory ros2 launch runs in)
    namespace  the node's namespace (default /). The scene files here use the
               bare node key `bfp_force_node:`, which ROS 2 applies in the root
               namespace only: under another namespace use a params file with a
               `/**:` or `/NS/bfp_force_node:` key.
    node       the node binary (default: the release build of this checkout,
               build it with cargo in release mode first)
    log_level  error, warn, info (default), debug or trace
    autostart  true (default): the node goes through configure and activate at
               start; false: it starts unconfigured, a managed node that a
               launch system or an operator moves through its lifecycle:
                 ros2 launch launch_config/bfp_force.launch.xml autostart:=false
                 ros2 lifecycle set /bfp_force_node configure
                 ros2 lifecycle set /bfp_force_node activate
    use_sim_time  true: the node's clock is /clock (what ros2 bag play and
               bfp play publish with their clock option); default false
  To record, set `record` in the params file, or at run time:
    ros2 param set /bfp_force_node record /data/run1.mcap

  Why <executable cmd=...> and not <node pkg=... exec=...>: <node> finds its
  program through the ament index of an installed colcon package
  (lib/PKG/EXEC under a prefix in AMENT_PREFIX_PATH), and bfp_force_node is a
  cargo binary that is no colcon package (only its interface package
  msg/bfp_interfaces is). <executable> runs the binary by path. The ROS
  arguments <node> would have added (params file, namespace) are passed by hand
  in its ROS arguments; the node parses them itself (ros2-client does not), with
  the rcl rules. Launch stops it with SIGINT, on which it finishes any
  recording and exits 0.
-->
<launch>
  <arg name="params" default="$(dirname)/bfp_pull.yaml"
       description="ROS 2 params file with the scene"/>
  <arg name="namespace" default="/" description="namespace of the node"/>
  <arg name="node" default="$(dirname)/../target/release/bfp_force_node"
       description="the bfp_force_node binary"/>
  <arg name="log_level" default="info" description="log level"/>
  <arg name="autostart" default="true" description="configure and activate at start (false: a managed node, unconfigured)"/>
  <arg name="use_sim_time" default="false" description="the node's clock is /clock"/>

  <executable name="bfp_force_node" output="screen"
              cmd="$(var node) --ros-args --params-file $(var params) -r __ns:=$(var namespace) --log-level $(var log_level) -p autostart:=$(var autostart) -p use_sim_time:=$(var use_sim_time)">
    <env name="ROS_DISTRO" value="kilted"/>
  </executable>
</launch>
