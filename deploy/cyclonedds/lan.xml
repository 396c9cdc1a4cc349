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
    <Internal>
      <!-- A reliable KEEP_LAST writer asks its readers for acknowledgements only when it has paused
           for 0.8 of this interval (Cyclone 0.10; its watermarks do not apply to KEEP_LAST). A
           writer that never pauses for 80 ms (the default 100 ms) is never acknowledged, so the last
           sample and the unregistration of every instance that has gone stay in its history: memory
           that grows with every distinct vehicle id. At 2 ms the intent writer is acknowledged many
           times a second even at 2,000 vehicles (docs/service.md, "The intent writer's history"). -->
      <HeartbeatInterval min="1 ms" minsched="1 ms">2 ms</HeartbeatInterval>
    </Internal>
  </Domain>
</CycloneDDS>
