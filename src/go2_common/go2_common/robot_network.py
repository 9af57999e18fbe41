"""The DDS set-up of robot mode: the stack's ROS 2 graph on the robot's domain and network
interface, where the Go2 (or Unitree's simulator) speaks rt/lowstate and rt/lowcmd.

The Go2 runs CycloneDDS on domain 0 over its Ethernet interface; Unitree's simulator uses
domain 1 on ``lo``.  The stack's nodes talk to it directly: Fast DDS (the ROS wheels'
middleware) and CycloneDDS interoperate over RTPS, and ``unitree_go``'s messages are the
robot's types (docs/robot.md, measured against a CycloneDDS peer).  What has to be set:

- ``ROS_DOMAIN_ID`` = the robot's domain;
- discovery beyond localhost (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``): the robot is
  another host, and CycloneDDS announces itself by multicast;
- a Fast DDS profile that binds the UDP transport to the robot's interface only (so that
  a laptop with Wi-Fi and Ethernet does not send 500 Hz traffic over both), plus shared
  memory for the stack's own processes.
"""

from __future__ import annotations

import fcntl
import ipaddress
import socket
import struct
from pathlib import Path

#: Linux ioctl that reads an interface's IPv4 address (linux/sockios.h).
_SIOCGIFADDR = 0x8915


class NetworkInterfaceError(ValueError):
    """A network interface that does not exist or has no IPv4 address."""


def interface_names() -> list[str]:
    """The network interfaces of this machine."""
    return [name for _, name in socket.if_nameindex()]


def interface_ipv4(name: str) -> str:
    """The IPv4 address of interface ``name``; raises NetworkInterfaceError."""
    names = interface_names()
    if name not in names:
        raise NetworkInterfaceError(f"no network interface {name!r} (this machine has: {', '.join(names)})")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            packed = fcntl.ioctl(sock.fileno(), _SIOCGIFADDR, struct.pack("256s", name.encode()[:15]))
        except OSError as exc:
            raise NetworkInterfaceError(f"network interface {name!r} has no IPv4 address ({exc.strerror})") from None
    return str(ipaddress.IPv4Address(packed[20:24]))


def fastdds_profile(address: str, announce_period_s: float = 0.3) -> str:
    """A Fast DDS XML profile whose participants use UDP on ``address`` only (and shared
    memory between local processes); participant announcements every ``announce_period_s``
    (as config/fastdds_profile.xml, for quick discovery)."""
    ipaddress.IPv4Address(address)  # ValueError on a bad address
    seconds = int(announce_period_s)
    nanoseconds = int(round((announce_period_s - seconds) * 1e9))
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- Written by go2_common.robot_network for robot mode: UDP on {address} only, plus SHM. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>robot_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>{address}</address>
      </interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>local_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="go2_robot_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>robot_udp</transport_id>
        <transport_id>local_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>10</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>{seconds}</sec>
            <nanosec>{nanoseconds}</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""


def robot_environment(interface: str, domain_id: int, profile_dir: Path) -> dict[str, str]:
    """Environment variables for the stack's processes in robot mode (the profile is written
    to ``profile_dir``); raises NetworkInterfaceError or ValueError."""
    if not 0 <= domain_id <= 232:
        raise ValueError(f"domain id {domain_id} is outside [0, 232]")
    address = interface_ipv4(interface)
    profile_dir.mkdir(parents=True, exist_ok=True)
    profile = profile_dir / "fastdds_robot_profile.xml"
    profile.write_text(fastdds_profile(address))
    return {"ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
            "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile),
            "FASTDDS_DEFAULT_PROFILES_FILE": str(profile), "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}
