<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS beside lanecastd on a LAN, as deploy/cyclonedds/lan.xml sets Cyclone up: UDP only (no
     shared memory, which only Fast DDS peers speak), multicast discovery on the standard RTPS
     ports (Fast DDS's default), data by unicast. Select it with FASTRTPS_DEFAULT_PROFILES_FILE
     (Fast DDS 2.x). tests/deploy/two_hosts_test.sh reads intents with it across two network
     namespaces. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>lan_udp</transport_id>
        <type>UDPv4</type>
        <!-- lanecastd writes a frame's intents of a whole fleet in a burst (2,000 egos: ~0.5 MB
             within a few ms): a socket buffer of the system's default drops most of it. 4 MiB
             needs net.core.rmem_max at least as high. -->
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="lanecast_lan" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>lan_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <!-- as Cyclone's lan.xml: a dead participant is forgotten after 5 s -->
            <leaseDuration>
              <sec>5</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
