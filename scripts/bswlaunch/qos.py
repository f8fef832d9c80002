"""Per-host QoS files: the project's QoS file with one UDPv4 transport bound to the host's own
LAN address (an interface whitelist), Fast DDS's built-in transports (shared memory included)
off, and, with a Discovery Server, the server as the only discovery peer."""

# A host back on the LAN gets, in one burst, the datagrams its peers' kernels queued while they
# looked its address up again (ARP): at the default 208 KiB the ground station's socket
# overflowed on the return of a 5 s cut. The kernel caps this at net.core.rmem_max.
RECEIVE_BUFFER = 4 * 1024 * 1024
TRANSPORT_ID = "bsw_lan_udp"
SERVER_PORT = 11811
# fast-discovery-server's GUID prefix for -i 0.
SERVER_PREFIX = "44.53.00.5f.45.50.52.4f.53.49.4d.41"


class QosError(Exception):
    pass


def _insert(text, after, block, source):
    if text.count(after) != 1:
        raise QosError(f"{source}: cannot find '{after}' once: is it the project's QoS file?")
    return text.replace(after, after + block)


def host_qos(text, address, server=None, receive_buffer=RECEIVE_BUFFER, source="QoS file"):
    """The host's QoS file (text) made from the project's (`text`): UDP on `address` only; with
    `server` (an address), a client of the Discovery Server there."""
    text = _insert(text, "<profiles>", f"""
    <!-- bswlaunch: this host's LAN address only, over UDP; no shared memory. -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>{TRANSPORT_ID}</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
        <!-- The kernel caps this at net.core.rmem_max: a host back from an outage gets its
             peers' queued datagrams in one burst. -->
        <receiveBufferSize>{receive_buffer}</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>""", source)
    text = _insert(text, '<participant profile_name="bsw.participant">\n      <rtps>', f"""
        <userTransports><transport_id>{TRANSPORT_ID}</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>""", source)
    if server is not None:
        text = _insert(text, "<discovery_config>", f"""
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="{SERVER_PREFIX}">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>{server}</address><port>{SERVER_PORT}</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>""", source)
    return text


def discovery_server_qos(address):
    """The Discovery Server's own QoS file: on `address` only, over UDP. With its default
    transports it announces every interface and shared memory, and clients bound to one
    interface (Fast DDS 2.9) then barely exchange anything (the lockstep stuck at step 0)."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>{TRANSPORT_ID}</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="bsw.discovery_server" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>{TRANSPORT_ID}</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin><discovery_config><discoveryProtocol>SERVER</discoveryProtocol></discovery_config></builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def write_host_qos(source_path, dest_path, address, server=None, receive_buffer=RECEIVE_BUFFER):
    with open(source_path) as f:
        text = f.read()
    with open(dest_path, "w") as f:
        f.write(host_qos(text, address, server, receive_buffer, source=str(source_path)))
