<?xml version="1.0" encoding="UTF-8"?>
<!-- A cloud host: selectors, map stores, ingest and summarizer, reached by the vehicles over
     unicast. PERENNIAL_DDS_INTERFACE names the interface that faces the vehicles and
     PERENNIAL_VEHICLE_PEER one vehicle address to contact first (vehicles also contact the
     cloud, so either side can start first). More participants share a cloud host than a
     vehicle, hence the larger index range; it also bounds the ports this host's participants
     announce themselves to on each vehicle (a vehicle uses 0-9), so it stays small: every
     participant index costs an announcement per participant and round over the downlink. A
     vehicle reaches the cloud's indices 0-9 itself; a cloud participant of a higher index is
     found by its own announcements to the vehicles. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${PERENNIAL_DDS_INTERFACE:-lo}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>19</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
        <Peer address="${PERENNIAL_VEHICLE_PEER:-127.0.0.1}"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
