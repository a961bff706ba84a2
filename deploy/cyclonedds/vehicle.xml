<?xml version="1.0" encoding="UTF-8"?>
<!-- A vehicle: its own services talk over loopback, the cloud is reached by unicast over the
     uplink interface. Set PERENNIAL_DDS_INTERFACE (e.g. wlan0, or veth0 in the two-host
     network-namespace tests) and PERENNIAL_CLOUD_PEER (the cloud host's address) in the
     environment; Cyclone expands ${...} when it reads the configuration. Multicast stays off:
     cellular and namespace links do not carry it.
     MaxAutoParticipantIndex: without multicast, every participant announces itself (SPDP) to each
     peer on the port of every participant index up to this bound, periodically. A vehicle runs
     its three services, the launcher and a tool or two, so 9 (Cyclone's default: 10 ports)
     leaves room; the 32 of the loopback profile made each participant send 66 announcements a
     round, and the vehicles' announcements alone filled a 256 kbit/s uplink during discovery
     (deploy/two-host.sh measures the discovery traffic). -->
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
      <MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
        <Peer address="${PERENNIAL_CLOUD_PEER:-127.0.0.1}"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
