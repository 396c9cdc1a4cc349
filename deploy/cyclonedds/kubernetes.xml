<?xml version="1.0" encoding="UTF-8"?>
<!-- Kubernetes: pod networks rarely carry multicast, so discovery is unicast to peers named by
     stable DNS names: the StatefulSet's pods behind its headless Service
     (lanecastd-N.lanecastd.NAMESPACE.svc). A client (a source, a monitor) with this configuration
     announces itself to them, which makes it known both ways: no peer list of clients is needed.
     ${VAR} is expanded by Cyclone from the environment (POD_NAMESPACE is set from the downward API
     in the manifests). Peers are resolved once, when the domain starts (hence the StatefulSet's
     OrderedReady start). ParticipantIndex must be auto for unicast discovery (its
     default, none, breaks it), and the maximum is raised above the default 9 because every process
     of a pod (service, sidecars, clients) takes an index. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
      <!-- A dead participant is forgotten after 5 s (default 10 s), before a restarted instance is
           back: see docs/service.md, "Failover". -->
      <LeaseDuration>5 s</LeaseDuration>
      <Peers>
        <Peer address="lanecastd-0.lanecastd.${POD_NAMESPACE}.svc.cluster.local"/>
        <Peer address="lanecastd-1.lanecastd.${POD_NAMESPACE}.svc.cluster.local"/>
        <Peer address="lanecastd-2.lanecastd.${POD_NAMESPACE}.svc.cluster.local"/>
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
