<?xml version="1.0" encoding="UTF-8"?>
<!-- A LAN without multicast: discovery by unicast to peers, data by unicast. The peers are the
     hosts that run lanecastd or its clients, given where the configuration is used, after this file
     in CYCLONEDDS_URI (Cyclone merges the parts; each host lists every host, itself included, so
     that processes on one host find each other too):
       CYCLONEDDS_URI='file:///etc/lanecast/cyclonedds/lan-unicast.xml,<Discovery><Peers><Peer address="10.0.0.1"/><Peer address="10.0.0.2"/></Peers></Discovery>'
     The interface is chosen automatically (the first non-loopback one); set NetworkInterface to
     pin it. tests/deploy/two_hosts_test.sh runs it across two network namespaces. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Unicast discovery probes the peers' ports of participant indexes 0..max: auto is needed
           (its default, none, breaks it), and every process on a host takes an index. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <!-- A dead participant is forgotten after 5 s (default 10 s), before a restarted instance is
           back: see docs/service.md, "Failover". -->
      <LeaseDuration>5 s</LeaseDuration>
    </Discovery>
    <Internal>
      <!-- The intent writer is acknowledged often enough that its history does not grow with every
           vehicle id that has gone (docs/service.md, "The intent writer's history"). -->
      <HeartbeatInterval min="1 ms" minsched="1 ms">2 ms</HeartbeatInterval>
    </Internal>
  </Domain>
</CycloneDDS>
