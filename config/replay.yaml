# Replay contract of the gaitstab graph: what `gaitstab replay` publishes from a bag, what it records,
# and which outputs each input message must cause (matched by header.stamp) in lockstep mode:
# every scan gives one gait_state, one com_state and one fall_risk with the scan's stamp (each scan its own,
# also when two scans share a stamp). The camera topics drive no outputs: they are published, in bag order,
# before the scans that follow them (gaitstab_ros.rostools.replay says how that order reaches the com_estimator).
replay:
  timeout: 3.0          # [s] of the graph's silence (no owed output), not of wall time, before a wait gives up
  discovery_timeout: 60.0
  inputs:
    - topic: /camera/depth/camera_info
    - topic: /camera/depth/image_raw
    - topic: /body_keypoints
    - topic: /scan
      expect: {/gait_state: 1, /com_state: 1, /fall_risk: 1}
  outputs:
    - {topic: /gait_state, type: gaitstab_msgs/msg/GaitState}
    - {topic: /com_state, type: gaitstab_msgs/msg/CenterOfMass}
    - {topic: /fall_risk, type: gaitstab_msgs/msg/FallRisk}
