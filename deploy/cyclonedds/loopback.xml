<?xml version="1.0" encoding="UTF-8"?>
<!-- Default Perennial profile: the whole mesh on one machine, loopback only, no multicast
     (the lo interface has none). Discovery is unicast to 127.0.0.1 over the participant-index
     port range; 32 indices leave room for every service of a few vehicles plus tools and tests
     (Cyclone's default of 9 runs out at about ten processes). perennial::dds embeds this file
     at build time and appends Discovery/Tag and ExternalDomainId when asked.
     LeaseDuration: a participant that dies without a word (SIGKILL) is dropped after 2 s rather
     than Cyclone's default 10 s. Until then its reliable readers hold back every writer that
     serves them (the map store's chunks wait for acknowledgements that never come), so the
     lease bounds how long a killed service delays its successor. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <LeaseDuration>2s</LeaseDuration>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
