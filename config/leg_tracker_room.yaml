# Leg tracker on recordings from a fixed laser in a room (the shared real bags from angusleigh/leg_tracker), not on
# the rollator: the laser frame is base_link (no mounting offset, facing +x) and the region of interest is the
# room. People walk past in any direction rather than behind a rollator, so the forward-swing model is switched
# off (swing speed 0: stance and swing differ only in damping) and velocities are allowed to be larger.
# Parameters not set here take the defaults of gaitstab_ros/legs/config.py.
/leg_tracker:
  ros__parameters:
    laser_x: 0.0
    laser_y: 0.0
    laser_yaw: 0.0
    roi_x_min: -6.0
    roi_x_max: 6.0
    roi_y_min: -6.0
    roi_y_max: 6.0
    # legs in trousers 2-4 m away: wider and flatter arcs than bare shanks 0.5 m from the laser
    leg_width_max: 0.25
    blob_width_max: 0.5
    max_leg_radius: 0.3
    swing_speed_init: 0.0
    swing_speed_min: 0.0
    stance_velocity_std: 0.8
    stance_damping: 2.0
    swing_damping: 2.0
    lateral_velocity_std: 0.8
    lateral_damping: 2.0
    init_velocity_std: 0.8
    max_leg_separation: 0.8
    max_coast_time: 1.0
    ignore_circles: []
    # frame of the scans (checked, /diagnostics): demo_stationary's /scan is in `laser`; positive_1's /training_scan
    # is in `right_laser` (run the node on it with -p laser_frame:=right_laser)
    laser_frame: laser
    # no handles here: a track may start on anyone in the room (the pair nearest the laser first) and follow
    # them anywhere in it; people walk in any direction, so their legs may be a whole step apart in y
    user_x: 0.0
    user_y: 0.0
    user_start_radius: 6.0
    user_max_offset: 8.5
    max_lateral_separation: 0.8
    # the laser does not move: where leg candidates have stood for 5 s is furniture (no track starts there, and a
    # track left at rest on it after its person walked on is dropped)
    static_after: 5.0
