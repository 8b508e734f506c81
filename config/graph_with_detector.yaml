# The gaitstab graph with the optional pose_detector (MediaPipe; install requirements-detector.lock, which
# `make setup` does unless NO_DETECTOR=1):  gaitstab launch config/graph_with_detector.yaml
# config/graph.yaml plus the detector, which turns camera/color/image_raw into the body_keypoints that
# com_estimator lifts with the depth image. Not required: if it dies for good, the other nodes keep running
# (com_estimator predicts through the camera gap, then reports its CoM as STALE).
# Paths are relative to this file. Unknown keys are errors. ros2 launch: config/graph.launch.py with_detector:=true.
graph:
  name: gaitstab
  namespace: ""
  use_sim_time: false

nodes:
  - name: leg_tracker
    module: gaitstab_nodes.leg_tracker_node
    params: leg_tracker.yaml
    required: true
    respawn: true
    respawn_delay: 0.5
    respawn_max_delay: 4.0
    max_respawns: 10

  - name: com_estimator
    module: gaitstab_nodes.com_estimator_node
    params: com_estimator.yaml
    required: true
    respawn: true
    respawn_delay: 0.5
    respawn_max_delay: 4.0
    max_respawns: 10

  - name: stability_predictor
    module: gaitstab_nodes.stability_node
    params: stability_predictor.yaml
    required: true
    respawn: true
    respawn_delay: 0.5
    respawn_max_delay: 4.0
    max_respawns: 10

  - name: pose_detector
    module: gaitstab_nodes.pose_detector_node
    params: pose_detector.yaml
    required: false
    respawn: true
    respawn_delay: 0.5
    respawn_max_delay: 4.0
    max_respawns: 10
