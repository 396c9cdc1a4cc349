<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS beside lanecastd on one machine, as deploy/cyclonedds/loopback.xml sets Cyclone up:
     UDP on 127.0.0.1 only (no shared memory, which only Fast DDS peers speak), no multicast,
     unicast discovery to 127.0.0.1 over the participant indexes Cyclone may take (it allocates them
     automatically, up to 50). Select it with FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>51</maxInitialPeersRange>
        <!-- lanecastd writes a frame's intents of a whole fleet in a burst (2,000 egos: ~0.5 MB
             within a few ms): a socket buffer of the system's default drops most of it. 4 MiB is
             net.core.rmem_max on this machine; raise that first where it is lower. -->
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="lanecast_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <discovery_config>
            <!-- as Cyclone's loopback.xml: a dead participant is forgotten after 2 s -->
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
