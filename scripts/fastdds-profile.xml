<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for bfp_force's DDS tests (set by scripts/netns-run.sh as
  FASTDDS_DEFAULT_PROFILES_FILE). Fast DDS writers announce their samples
  with a heartbeat every 3 s by default; a RustDDS reliable reader that missed
  a writer's first samples (they were sent before the match) only gets them
  repaired at the next heartbeat, about 3 s late. A 100 ms heartbeat bounds
  that delay. Nothing else is changed: the ROS QoS of each endpoint still
  comes from the code.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="bfp_test_default_writer" is_default_profile="true">
      <times>
        <heartbeat_period>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
