<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults for the project's processes (set through FASTRTPS_DEFAULT_PROFILES_FILE
  by scripts/project_env.py unless the user sets their own).

  Why: on localhost about 40 % of new processes found the others only after up to ~3 s,
  when a lost first discovery reply waits for the next participant announcement (3 s by
  default).  Announcing every 0.3 s bounds that to ~0.3 s; the cost is a few small
  loopback packets per second per process.  Everything else stays at the defaults.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="go2_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>10</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>300000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
