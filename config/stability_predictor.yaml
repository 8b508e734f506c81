# Parameters of the stability predictor node (declarations, types and ranges: gaitstab_ros/stability/config.py).
/stability_predictor:
  ros__parameters:
    model_file: stability_fc_lstm.json
    inference: windowed
    threads: 1
    # the alarm: chosen by `gaitstab train` on the validation split (the last 20 % of every training session;
    # models/stability_fc_lstm.json, "alarm"), never on test data
    on_threshold: 0.8
    off_threshold: 0.7
    min_off_frames: 8
    min_on_frames: 3
    evidence_level: 0.2
    evidence_threshold: 16.0
    warmup_frames: 40
    max_input_age: 0.25
    pair_timeout: 0.1
    max_com_age: 1.0
    alarm_beyond_horizon: false
    max_clock_skew: 0.1
    heartbeat_period: 0.1
    deadline: 0.2
    diagnostics_period: 1.0
    frame_id: base_link
    publish_markers: true
