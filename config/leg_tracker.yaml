# Parameters of the leg_tracker node (laser leg tracker: IMM particle filters + joint PDA, Chalvatzaki et al.
# RA-L 2018). Every parameter is set here; types, ranges and descriptions live in gaitstab_ros/legs/config.py
# (`gaitstab doctor` validates this file against them; regenerate with gaitstab_ros.legs.config.params_yaml).
# Frames: base_link x forward, y left, z up; the user walks behind the rollator at negative x. Units SI.
# The defaults match the simulated rollator (laser at x = -0.25 m facing backwards) and were tuned on simulated
# seeds 101-103 of the default cohort and 104 of the healthy one (never on the held-out evaluation seeds; see
# docs/results.md); the motion roles and phase prior were re-fitted to the simulator's walker from real gait
# (gaitstab_ros/sim/gait_walker.py); round 2 added the fore-aft separation term (double_support_*).
/leg_tracker:
  ros__parameters:
    # seed of the tracker's random number generator (runs are reproducible) (0..inf)
    seed: 0
    # frame of the published gait_state (the robot frame)
    frame_id: base_link
    # laser position in base_link, x [m] (-5..5)
    laser_x: -0.25
    # laser position in base_link, y [m] (-5..5)
    laser_y: 0.0
    # laser yaw in base_link (pi: facing backwards, at the user) [rad] (-6.28319..6.28319)
    laser_yaw: 3.141592653589793
    # region of interest in base_link: minimum x (behind the rollator) [m] (-50..50)
    roi_x_min: -1.4
    # region of interest in base_link: maximum x (legs step under the rollator's frame) [m] (-50..50)
    roi_x_max: -0.1
    # region of interest in base_link: minimum y [m] (-50..50)
    roi_y_min: -0.5
    # region of interest in base_link: maximum y [m] (-50..50)
    roi_y_max: 0.5
    # parts of the rollator in the scan plane (frame tubes) whose returns are dropped: x, y, radius triples in base_link [m]; empty for none (-50..50)
    ignore_circles: [-0.27, 0.28, 0.04, -0.27, -0.28, 0.04]
    # distance between consecutive valid returns that starts a new segment [m] (0.005..1)
    jump_distance: 0.05
    # returns this close to the best line through a mostly straight segment wider than leg_width_max are a wall and dropped (a leg touching the wall stays); 0 (default) switches it off: it finds such legs but did not improve tracking on the simulated tuning seeds [m] (0..0.5)
    wall_tolerance: 0.0
    # fewest returns in a segment for it to be a leg candidate (1..1000)
    min_points: 3
    # narrowest segment (first to last return) taken for a leg (the rollator's frame tubes are narrower) [m] (0..1)
    leg_width_min: 0.045
    # widest segment taken for one leg; wider ones up to blob_width_max are split in two (both legs seen as one blob) [m] (0.01..2)
    leg_width_max: 0.2
    # widest segment taken for two legs seen as one blob [m] (0.01..3)
    blob_width_max: 0.42
    # effective leg radius at laser height: a leg's centre is placed pi/4 of it behind the centroid of its returns (an ideal circle seen whole from the front; shanks of 5.6-7.1 cm radius, elongated by their tilt and seen without their grazing edges, need 0.075 on the simulated tuning seeds) [m] (0..0.3)
    leg_radius: 0.075
    # a leg's centre is placed this share of the median width of the last width_window single-leg segments behind the centroid of its returns (it scales with the person's legs: 0.50-0.52 for every subject of the simulated tuning seeds); 0 uses pi/4 leg_radius (0..2)
    centre_depth_per_width: 0.51
    # single-leg segments whose median width sets the centre's depth (1..100000)
    width_window: 200
    # largest RMS distance of a segment's points from its fitted circle for it to be a leg candidate [m] (0..1)
    max_fit_residual: 0.03
    # largest radius of the circle fitted to a leg's returns (bigger round things such as pillars are not legs) [m] (0.01..1)
    max_leg_radius: 0.12
    # particles per leg and per gait-phase mode (4 modes, 2 legs) (8..10000)
    particles_per_mode: 128
    # position spread of particles at (re)initialisation [m] (0..1)
    init_position_std: 0.03
    # velocity spread of particles at (re)initialisation [m/s] (0..5)
    init_velocity_std: 0.3
    # stance leg: spread of its velocity about the ground velocity [m/s] (0..5)
    stance_velocity_std: 0.25
    # swing leg: spread of its velocity as a fraction of its mean swing speed (a minimum-jerk swing has 0.65; the shank at laser height on real gait about 0.2-0.3) (0..5)
    swing_velocity_spread: 0.25
    # stance leg: rate at which its velocity relaxes to the ground velocity [1/s] (0.1..500)
    stance_damping: 500.0
    # swing leg: rate at which its velocity relaxes to its mean swing velocity [1/s] (0.1..500)
    swing_damping: 500.0
    # pre-swing (the trailing leg of a double support: foot down, knee flexing): its mean forward speed over the ground as a share of the mean swing speed; its velocity spread lies between the stance and swing spreads in the same share; 0: it moves like a stance leg (0..1)
    preswing_speed_share: 0.45
    # loading (the leading leg of a double support: heel just down, the shank still rolling forward over it): its mean forward speed over the ground as a share of the mean swing speed, spread and damping as a stance leg's; 0: it moves like a stance leg (0..1)
    loading_speed_share: 0.35
    # first guess of a swing leg's mean speed relative to the stance leg, before it is learnt from the walk [m/s] (0..5)
    swing_speed_init: 0.8
    # smallest swing speed relative to the stance leg the model assumes [m/s] (0..5)
    swing_speed_min: 0.3
    # spread of a leg's lateral velocity about the ground's [m/s] (0..5)
    lateral_velocity_std: 0.1
    # rate at which a leg's lateral velocity relaxes to the ground's [1/s] (0.1..500)
    lateral_damping: 5.0
    # time constant of the online estimates of the stance legs' velocity (the ground in base_link) and of the swing speed [s] (0.01..100)
    speed_tau: 2.0
    # std of a single-leg detection's position [m] (0.0001..1)
    measurement_std: 0.008
    # std of a detection split from a two-leg blob [m] (0.0001..1)
    merged_measurement_std: 0.035
    # probability that a visible leg gives a detection (0.01..0.999)
    detection_probability: 0.99
    # spatial density of false detections in the region of interest [1/m^2] (1e-06..10000)
    clutter_density: 2.0
    # probability mass of the validation gate (chi-square, 2 dof) (0.5..0.999999)
    gate_probability: 0.999999
    # the left leg never takes a detection more than this to the right of the right leg's (legs pass front to back, not sideways); large values switch the rule off [m] (0..10)
    lateral_order_margin: 0.05
    # row-major 4x4 Markov matrix over the gait phases (LDS, LS/RSw, RDS, RS/LSw) for one step of transition_dt; rows sum to 1 (0..1)
    transition_matrix: [0.8, 0.19, 0.0, 0.01, 0.0, 0.9, 0.093, 0.007, 0.01, 0.0, 0.8, 0.19, 0.093, 0.007, 0.0, 0.9]
    # scan period for which transition_matrix is written; other periods rescale the probability of staying in a phase [s] (0.001..1)
    transition_dt: 0.04
    # model the end of each swing as a state of its own: the swinging leg has stopped (it moves like a stance leg) but the foot is not down yet, so a double support is named only once the stop has lasted (see terminal_swing_stay); off: on real gait the shank at laser height still moves forward at heel strike (it helped on the old minimum-jerk walker only)
    terminal_swing: false
    # probability of staying in terminal swing for one step of transition_dt (0: it lasts exactly one scan) (0..0.95)
    terminal_swing_stay: 0.4
    # a double support is named after the leading foot: the left leg this far ahead of the right makes LDS 73% likely against RDS (logistic); 0 leaves it to the phase order [m] (0..10)
    leading_foot_scale: 0.05
    # likelihood term of the legs' fore-aft separation: with the legs closer than this along x (base_link) a double support is down-weighted (logistic of width double_support_separation_width; half weight at this separation); 0: off [m] (0..1)
    double_support_min_separation: 0.05
    # width of the logistic of double_support_min_separation [m] (0.001..1)
    double_support_separation_width: 0.02
    # gait-phase probabilities at (re)start (0..1)
    initial_mode_probabilities: [0.25, 0.25, 0.25, 0.25]
    # a leg is visible in a scan when the probability that it was detected exceeds this (0..1)
    visible_threshold: 0.5
    # a leg undetected this long takes an unclaimed detection next to the other leg (on its own side) and restarts there [s] (0..60)
    reacquire_after: 0.0
    # both legs not detected for longer than this: the track is lost (LOST, restart) [s] (0..60)
    max_coast_time: 0.8
    # one leg not detected for longer than this while the other is: the track is lost; until then it holds on the visible leg (PARTIAL, the hidden leg predicted by the phase model and kept within max_leg_separation of the visible one) [s] (0..60)
    max_one_leg_time: 2.0
    # start a track from a single leg candidate in the start region when no leg pair is seen (PARTIAL until the other leg appears; the hidden leg placed beside it)
    one_leg_start: true
    # a coasting leg (the other not detected either) whose position std exceeds this is lost [m] (0.01..10)
    max_position_std: 0.25
    # no track starts on a leg candidate where candidates have stood this long (furniture seen by a laser that does not move; 0: off, as on a rollator, whose laser moves with the user) [s] (0..3600)
    static_after: 0.0
    # where the user's legs are expected, x in base_link (behind the rollator, between the handles); tracks start on the leg pair nearest this point [m] (-20..20)
    user_x: -0.75
    # where the user's legs are expected, y in base_link [m] (-20..20)
    user_y: 0.0
    # tracks start only on legs within this distance of (user_x, user_y) [m] (0.01..50)
    user_start_radius: 0.5
    # the user's two legs are never farther apart than this across (y in base_link): a leg pair wider than this is not the user (a companion's leg beside the user's), so no track starts on it, and a track that becomes so wide with both legs seen restarts; set it to max_leg_separation where people walk in any direction (a room) [m] (0.02..5)
    max_lateral_separation: 0.4
    # a track whose legs' midpoint moves farther than this from (user_x, user_y) followed someone else: it is dropped (restart) [m] (0.01..50)
    user_max_offset: 0.75
    # closer than this the two tracks have merged onto one leg (restart) [m] (0..1)
    min_leg_separation: 0.04
    # two detections farther apart than this are not one person's legs [m] (0.05..5)
    max_leg_separation: 0.8
    # a gap between scans longer than this restarts the tracks [s] (0.01..3600)
    max_time_gap: 1.0
    # frame_id the scans must carry (the laser whose pose laser_x, laser_y, laser_yaw give); another one is counted and reported as a WARN on /diagnostics; empty: not checked
    laser_frame: laser
    # leg candidates seen outside the region of interest and none inside for this long: a WARN on /diagnostics (the ROI or the laser pose is probably wrong) [s] (0.1..3600)
    roi_warn_after: 3.0
    # period of the /diagnostics status (scans, invalid scans, frames, ROI, tracks) [s] (0.05..60)
    diagnostics_period: 1.0
    # a scan whose stamp is older than this on the node clock when it reaches the node is counted late on /diagnostics (dropped scans are counted from gaps in the stamps); more than 1 late or dropped per second: a WARN [s] (0.001..60)
    max_input_delay: 0.1
    # take the laser's pose from /tf_static (the chain of static transforms from frame_id to laser_frame; transient-local, reliable, depth 100 as tf2's static listener) instead of laser_x, laser_y, laser_yaw, which are used until it is found (and when it cannot be: logged, and shown on /diagnostics)
    extrinsics_from_tf_static: false
