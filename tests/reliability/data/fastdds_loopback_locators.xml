<?xml version="1.0" encoding="UTF-8"?>
<!-- Candidate loopback profile (docs/security.md): the transports of src/stipp_msgs/config/fastdds_loopback.xml plus
     explicit 127.0.0.1 metatraffic/default unicast locators and initial peer. Used without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
     every socket of a participant is bound to 127.0.0.1. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>stipp_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>stipp_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="stipp_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>stipp_udp_loopback</transport_id>
          <transport_id>stipp_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
