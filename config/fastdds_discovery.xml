<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS discovery settings for the gaitstab nodes and tools (docs/ros2.md, "DDS discovery").

  Why: with Fast DDS's defaults a participant that joins a running graph (a respawned node, a replay tool)
  is often matched only at the next periodic announcement of its peers, every 3 s; measured on localhost,
  10 joins: 0.12-3.04 s, half of them ~2.5 s, so a respawned safety node stayed blind for seconds. Announcing
  every 0.25 s bounds that: 10 joins 0.12-0.36 s. The traffic is one small packet per participant per 0.25 s.

  Applied by gaitstab_ros.launch.dds (FASTRTPS_DEFAULT_PROFILES_FILE, the variable Fast DDS 2.x of ROS 2
  Jazzy reads) unless that variable or FASTDDS_DEFAULT_PROFILES_FILE is already set, another RMW is chosen,
  or GAITSTAB_DDS_PROFILE=none. Only the discovery timing is changed: transports, domain, discovery range
  (ROS_AUTOMATIC_DISCOVERY_RANGE) and peers stay as rmw_fastrtps sets them.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gaitstab_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <!-- a peer silent this long is dropped (default 20 s): a killed node's endpoints go sooner -->
          <leaseDuration><sec>10</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
