<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile that keeps every stipp participant on loopback: shared memory plus UDPv4 bound to 127.0.0.1.
     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone only limits where discovery is *sent*; Fast DDS would still bind its
     unicast sockets to 0.0.0.0. tools/stipp_env.sh and every node's main() point FASTRTPS_DEFAULT_PROFILES_FILE here
     unless the user opted out (STIPP_ALLOW_NETWORK=1) or set their own profile. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>stipp_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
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
      </rtps>
    </participant>
  </profiles>
</dds>
