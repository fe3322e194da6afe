<?xml version="1.0" encoding="UTF-8"?>
<!--
  Sextant's Fast DDS profiles for a LAN: Fast DDS's builtin transports (UDPv4 on every interface,
  plus shared memory between processes of this machine) and its default discovery (SPDP
  multicast on every interface). An explicit choice: poses and status leave the machine. Same
  profile names and writer QoS as sextant-loopback.xml. Tests never use this file.
  Shared memory leaves fastrtps_* files in /dev/shm when a process is killed with SIGKILL;
  `fastdds shm clean` removes them.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="sextant_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <!-- As in sextant-loopback.xml: the reply to a first announcement may be lost. -->
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <useBuiltinTransports>true</useBuiltinTransports>
      </rtps>
    </participant>

    <data_writer profile_name="sextant_pose_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
        <resourceLimitsQos>
          <max_samples>1</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
          <extra_samples>1</extra_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>200000000</nanosec></period></deadline>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>

    <data_writer profile_name="sextant_status_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
  </profiles>
</dds>
