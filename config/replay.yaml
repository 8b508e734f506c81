# Replay contract of the gaitstab graph: what `gaitstab replay` publishes from a bag, what it records,
# and which outputs each input message must cause (matched by header.stamp) in lockstep mode:
# every scan gives one gait_state, one com_state and one fall_risk with the scan's stamp (each scan its own,
# also when two scans share a stamp). The camera topics drive no outputs, but the com_state of every later scan
# depends on them: they are published, in bag order, before the scans that follow them, and the com_estimator
# acknowledges each one it has taken on /com_estimator/consumed (std_msgs/Header: its stamp, frame_id its
# topic). Lockstep publishes a scan only once every camera message before it is acknowledged, so the scan's
# gait_state cannot overtake one in the com_estimator's executor (docs/two_hosts.md, "Lockstep across hosts").
replay:
  timeout: 3.0          # [s] of the graph's silence (no owed output or ack), not of wall time, before a wait gives up
  discovery_timeout: 60.0
  inputs:
    - topic: /camera/depth/camera_info
      ack: /com_estimator/consumed
    - topic: /camera/depth/image_raw
      ack: /com_estimator/consumed
    - topic: /body_keypoints
      ack: /com_estimator/consumed
    - topic: /scan
      expect: {/gait_state: 1, /com_state: 1, /fall_risk: 1}
  outputs:
    - {topic: /gait_state, type: gaitstab_msgs/msg/GaitState}
    - {topic: /com_state, type: gaitstab_msgs/msg/CenterOfMass}
    - {topic: /fall_risk, type: gaitstab_msgs/msg/FallRisk}
