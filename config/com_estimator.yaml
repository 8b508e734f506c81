# Parameters of the com_estimator node (types, ranges, units and descriptions: gaitstab_ros/com/config.py;
# `gaitstab doctor` validates this file against them). base_link: x forward, y left, z up; the user walks
# behind the rollator at negative x. SI units. `gaitstab evaluate com` runs the same file offline.
/com_estimator:
  ros__parameters:
    # -- frames and camera pose (simulator: docs/simulator.md, Kinect v1 class camera at the front of the frame)
    base_frame: base_link
    camera_position: [0.15, 0.0, 1.05]
    camera_rpy: [0.0, -0.06, 3.141592653589793]
    # the camera pose from /tf_static instead of camera_position, camera_rpy (docs/ros2.md)
    extrinsics_from_tf_static: false
    camera_frame: camera_color_optical_frame
    # -- pairing keypoint frames with depth images by stamp
    sync_tolerance: 0.015
    sync_max_age: 0.5
    # -- CoM detection: keypoints -> 3D (depth window) -> base_link -> body-model votes -> median
    min_keypoint_confidence: 0.3
    min_torso_points: 2
    depth_half_window: 2
    depth_min: 0.2
    depth_max: 4.0
    depth_min_valid: 3
    depth_band: 0.08
    torso_min_height: 0.3
    torso_max_height: 2.2
    com_roi_x: [-1.4, -0.2]
    com_roi_y: [-0.7, 0.7]
    max_vote_spread: 0.12
    # -- ellipsoid body model, fitted on simulated training sessions (seeds 11 and 12, not the benchmark's;
    #    scripts/fit_com_body_model.py; docs/com.md)
    com_depth_offset_upper: 0.071
    com_depth_offset_hips: 0.04
    shoulder_half_width: 0.155
    hip_half_width: 0.095
    com_lateral_offset: 0.0
    com_trunk_fraction: 0.391
    # -- UKF: constant turn rate and velocity (ctrv) with the paper's sigma_v, sigma_omega; chosen over the
    #    paper's Eq. 1 on the training seeds 11-12 (15 Dec): equal mean RMSE, but only ctrv beats the raw
    #    detections on every training session (10/10 against 8/10; docs/results.md). obs_sigma,
    #    position_noise and velocity_damping chosen by measured error on training sessions (paper:
    #    0.15/0.20 m, 0, 0; docs/com.md)
    motion_model: ctrv
    sigma_v: 0.98
    sigma_omega: 1.88
    position_noise: 0.3
    velocity_damping: 0.5
    obs_sigma: [0.03, 0.03]
    init_sigma_v: 0.5
    init_sigma_omega: 1.0
    max_predict_step: 0.05
    # -- tracker logic
    gate_chi2: 13.815510557964274
    max_consecutive_rejections: 10
    # the UKF predicts through camera gaps up to this long (error table: docs/com.md, scripts/com_gap_error.py)
    prediction_horizon: 1.0
    max_measurement_delay: 0.5
    time_jump_tolerance: 1.0
    # -- diagnostics: inputs older than this when they arrive are late; dropped ones are gaps in the stamps
    max_input_delay: 0.1
    diagnostics_period: 1.0
