<?xml version="1.0" encoding="UTF-8" ?>
<!-- SPDX-License-Identifier: Apache-2.0 -->
<!-- Loopback only: no DDS discovery or data ever leaves this host. Discovery is unicast to
     127.0.0.1 over the participant-index ports (no multicast at all, so nothing can leak even
     if a route sends 239.255.0.1 out of a real interface). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" />
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>120</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1" />
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
