<?xml version="1.0" encoding="UTF-8"?>
<!-- One machine, loopback only: the demo, the tests and local load tests. No multicast (unicast
     discovery to 127.0.0.1 with automatic participant indexes), so processes on the same host find
     each other and nothing leaves the machine. Pick the domain per run (lanecastd's dds.domain_id, or
     the Domain id attribute / CYCLONEDDS_URI) so parallel runs never see each other. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
      <!-- A dead participant is forgotten after 2 s (default 10 s), before a restarted one comes
           up: see docs/service.md, "Failover". -->
      <LeaseDuration>2 s</LeaseDuration>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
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
