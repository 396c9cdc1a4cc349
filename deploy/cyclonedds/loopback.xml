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
  </Domain>
</CycloneDDS>
