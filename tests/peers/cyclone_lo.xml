<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on loopback only, for the integration tests (DESIGN.md section 4): interface lo,
     no multicast (lo has no multicast flag here), discovery by unicast to 127.0.0.1.
     Use with CYCLONEDDS_URI=file://<path to this file>. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <!-- Unicast discovery probes participant indices 0..MaxAutoParticipantIndex on each peer;
           the node (RustDDS) and the test's clients take the low ones. -->
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
