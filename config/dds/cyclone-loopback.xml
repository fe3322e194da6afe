<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS (0.10) on loopback, to talk to Sextant's Fast DDS loopback profile
  (sextant-loopback.xml): CYCLONEDDS_URI=file:///path/to/cyclone-loopback.xml.
  Cyclone treats lo as not multicast-capable, so discovery is unicast to 127.0.0.1; the short
  SPDP interval makes it find a Fast DDS participant that starts later within about a second
  (with the default 30 s it may not). ParticipantIndex auto puts it on the well-known unicast
  ports Fast DDS's 127.0.0.1 initial peer probes.
-->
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
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
      <SPDPInterval>1s</SPDPInterval>
    </Discovery>
  </Domain>
</CycloneDDS>
