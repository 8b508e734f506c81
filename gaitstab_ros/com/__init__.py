"""RGB-D pose to centre of mass (paper Sec. III-B): keypoints, depth lookup, body model, UKF, per-stamp logic.

Modules: ``types`` (data types), ``keypoints`` (names, MediaPipe mapping), ``mediapipe_backend`` (detector),
``depth`` (depth lookup, back-projection), ``transforms`` (camera extrinsics), ``body_model`` (keypoint-to-CoM
offsets), ``measurement`` (one frame -> one CoM detection), ``sync`` (stamp pairing), ``ukf`` (the filter),
``estimator`` (per-stamp tracker logic), ``pipeline`` (all of it per input), ``config`` (parameters),
``input_health`` (the inputs' health for ``/diagnostics``). No rclpy here: the node lives in ``gaitstab_nodes``;
message fields become these types in :mod:`gaitstab_ros.messages.camera`. The estimator's tools (Table II
evaluation, benchmark, synthetic scenes) are in :mod:`gaitstab_ros.lab.com`; nothing here imports them.
"""
