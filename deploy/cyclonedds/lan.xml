<?xml version="1.0" encoding="UTF-8"?>
<!-- A LAN (or a container network) where multicast works: SPDP discovery by multicast, data by
     unicast. The interface is chosen automatically (the first multicast-capable one); set
     NetworkInterface to pin it. The domain comes from lanecastd's dds.domain_id (or 0). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface autodetermine="true" priority="default" multicast="default"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <!-- A dead participant is forgotten after 5 s (default 10 s), before a restarted instance is
           back: see docs/service.md, "Failover". -->
      <LeaseDuration>5 s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
