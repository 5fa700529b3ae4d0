<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for shape messages larger than about 0.5 MB (meshes of tens of thousands
  of vertices, big clouds) between processes on one machine.

  Fast DDS's default shared-memory segment is 512 KB: a larger message stalls in it (a
  1.7 MB mesh took 17-19 ms one way here, 6-7 ms with this profile; docs/bench_node.md).
  This profile keeps shared memory and UDP, with a 16 MB segment.  Use it in the node's
  process and in the processes that publish to it:

    export FASTRTPS_DEFAULT_PROFILES_FILE=<share>/grasp_planner_ros/config/fastdds_large_messages.xml

  It is loaded by rmw_fastrtps_cpp only; other RMW implementations ignore it.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_16mb</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
      <maxMessageSize>4194304</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="grasp_planner_large_messages" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_16mb</transport_id>
        <transport_id>udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
