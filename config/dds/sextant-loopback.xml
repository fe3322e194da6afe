<?xml version="1.0" encoding="UTF-8"?>
<!--
  Sextant's Fast DDS profiles for one machine: UDPv4 on 127.0.0.1 only (no shared memory, so
  nothing in /dev/shm), discovery by multicast on lo plus unicast to 127.0.0.1. This is what
  sextant::dds builds in code when no profiles file is given; the profile names are the ones the
  code asks for (sextant_participant, sextant_pose_writer, sextant_status_writer).
  Use: sextantd / sextant echo with profiles set to this file, or FASTRTPS_DEFAULT_PROFILES_FILE
  for other Fast DDS programs (the participant profile is the default one).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sextant_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="sextant_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <!-- Both peers: the multicast one keeps Fast DDS to Fast DDS discovery fast (with
               127.0.0.1 alone a late reader waited ~3 s in half the runs); the unicast one is
               the only one Cyclone DDS with multicast off hears. -->
          <initialPeersList>
            <locator><udpv4><address>239.255.0.1</address></udpv4></locator>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <!-- Fast DDS 2.9 may lose the reply to a participant's first announcement; the two
               then match at the next one, so announce every 0.5 s rather than 3 s. -->
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>sextant_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- rt/<camera>/pose, rt/<camera>/pose_cov, <camera>/camera_pose. RELIABLE + VOLATILE +
         KEEP_LAST 1 matches reliable and best-effort volatile readers whose deadline is absent
         or at least the offered one (200 ms; sextant's deadline_ms option overrides it). One
         preallocated sample keeps writing free of allocation. -->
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

    <!-- <camera>/status: a late joiner gets the last status. -->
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
