"""The simulator's direct CDR encoders give the bytes rosbags' serialiser gives for the same messages."""

import math

import numpy as np

from gaitstab_ros.bag import typestore
from gaitstab_ros.sim import cdr

STAMPS = np.array([1_700_000_000_123_456_789, 1_700_000_001_000_000_000, 1_700_000_002_999_999_999])


def _header(ts, stamp: int, frame: str):
    T = ts.types
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=int(stamp // 1_000_000_000),
                                                                         nanosec=int(stamp % 1_000_000_000)),
                                    frame_id=frame)


def _ser(ts, msg) -> bytes:
    return bytes(ts.serialize_cdr(msg, msg.__msgtype__))


def _check(encoder, payloads, messages):
    ts = typestore()
    assert len(payloads) == len(messages)
    for data, msg in zip(payloads, messages):
        assert msg.__msgtype__ == encoder.msgtype
        assert data == _ser(ts, msg)
        ts.deserialize_cdr(data, encoder.msgtype)  # and it decodes


def test_laser_scan_and_image():
    ts, T = typestore(), typestore().types
    rng = np.random.default_rng(0)
    ranges = rng.random((3, 7)).astype(np.float32)
    ranges[0, 2], ranges[1, 3] = np.inf, np.nan
    enc = cdr.LaserScan("laser", 7, -1.0, 1.0, 0.3, 1e-4, 0.028, 0.02, 5.6)
    _check(enc, enc.encode_many(STAMPS, ranges),
           [T["sensor_msgs/msg/LaserScan"](header=_header(ts, s, "laser"), angle_min=-1.0, angle_max=1.0,
                                           angle_increment=0.3, time_increment=1e-4, scan_time=0.028, range_min=0.02,
                                           range_max=5.6, ranges=r, intensities=np.zeros(0, np.float32))
            for s, r in zip(STAMPS, ranges)])
    depth = rng.integers(0, 5000, (3, 4, 5)).astype(np.uint16)
    enc = cdr.Image("camera_depth_optical_frame", 4, 5, "16UC1", 10)
    _check(enc, enc.encode_many(STAMPS, depth),
           [T["sensor_msgs/msg/Image"](header=_header(ts, s, "camera_depth_optical_frame"), height=4, width=5,
                                       encoding="16UC1", is_bigendian=0, step=10,
                                       data=np.frombuffer(d.tobytes(), dtype=np.uint8))
            for s, d in zip(STAMPS, depth)])


def test_camera_info():
    ts, T = typestore(), typestore().types
    enc = cdr.CameraInfo("cam", 80, 60, 65.6, 65.7, 39.5, 29.5)
    _check(enc, enc.encode_many(STAMPS),
           [T["sensor_msgs/msg/CameraInfo"](
               header=_header(ts, s, "cam"), height=60, width=80, distortion_model="plumb_bob", d=np.zeros(5),
               k=np.array([65.6, 0, 39.5, 0, 65.7, 29.5, 0, 0, 1], dtype=float), r=np.eye(3).ravel(),
               p=np.array([65.6, 0, 39.5, 0, 0, 65.7, 29.5, 0, 0, 0, 1, 0], dtype=float), binning_x=0, binning_y=0,
               roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
            for s in STAMPS])


def test_ground_truth_messages():
    ts, T = typestore(), typestore().types
    rng = np.random.default_rng(1)
    pos, vel = rng.normal(size=(3, 2, 2)), rng.normal(size=(3, 2, 2))
    visible, phase = rng.random((3, 2)) < 0.5, np.array([0, 3, 2], dtype=np.uint8)
    enc = cdr.GaitState("base_link")
    msgs = []
    for i, s in enumerate(STAMPS):
        legs = [T["gaitstab_msgs/msg/LegState"](x=pos[i, k, 0], y=pos[i, k, 1], vx=vel[i, k, 0], vy=vel[i, k, 1],
                                                position_covariance=np.zeros(4), visible=bool(visible[i, k]))
                for k in (0, 1)]
        probs = np.zeros(4, dtype=np.float32)
        probs[phase[i]] = 1.0
        msgs.append(T["gaitstab_msgs/msg/GaitState"](header=_header(ts, s, "base_link"), left=legs[0], right=legs[1],
                                                     phase=int(phase[i]), phase_probabilities=probs, status=0, session_id=0))
    _check(enc, enc.encode_many(STAMPS, pos, vel, visible, phase), msgs)

    xyv = rng.normal(size=(3, 3))
    enc = cdr.CenterOfMass("base_link")
    _check(enc, enc.encode_many(STAMPS, xyv[:, 0], xyv[:, 1], xyv[:, 2]),
           [T["gaitstab_msgs/msg/CenterOfMass"](header=_header(ts, s, "base_link"), x=x, y=y, v=v, omega=0.0,
                                                covariance=np.zeros(16), measured=True, time_since_measurement=0.0,
                                                status=0, session_id=0) for s, (x, y, v) in zip(STAMPS, xyv)])

    P = T["geometry_msgs/msg/Point"]
    enc = cdr.PointStamped("base_link")
    _check(enc, enc.encode_many(STAMPS, xyv),
           [T["geometry_msgs/msg/PointStamped"](header=_header(ts, s, "base_link"), point=P(x=x, y=y, z=z))
            for s, (x, y, z) in zip(STAMPS, xyv)])

    poses = rng.normal(size=(3, 2, 7))

    def pose(p):
        return T["geometry_msgs/msg/Pose"](position=P(x=p[0], y=p[1], z=p[2]),
                                           orientation=T["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5],
                                                                                         w=p[6]))

    enc = cdr.PoseArray("base_link", 2)
    _check(enc, enc.encode_many(STAMPS, poses),
           [T["geometry_msgs/msg/PoseArray"](header=_header(ts, s, "base_link"), poses=[pose(q) for q in p])
            for s, p in zip(STAMPS, poses)])
    enc = cdr.PoseStamped("odom")
    _check(enc, enc.encode_many(STAMPS, poses[:, 0]),
           [T["geometry_msgs/msg/PoseStamped"](header=_header(ts, s, "odom"), pose=pose(p[0]))
            for s, p in zip(STAMPS, poses)])


def test_body_keypoints_with_and_without_a_person():
    ts, T = typestore(), typestore().types
    names = ("nose", "neck", "left_shoulder")
    rng = np.random.default_rng(2)
    kps = rng.random((3, 3, 3)) * [640, 480, 1]
    kps[0, 1] = 0.0  # not detected
    found = np.array([True, False, True])
    enc = cdr.BodyKeypoints("camera_color_optical_frame", 640, 480, names)
    K = T["gaitstab_msgs/msg/Keypoint"]
    msgs = [T["gaitstab_msgs/msg/BodyKeypoints"](
        header=_header(ts, s, "camera_color_optical_frame"), image_width=640, image_height=480,
        keypoints=[K(name=n, u=float(u), v=float(v), confidence=float(c)) for n, (u, v, c) in zip(names, kp)]
        if f else []) for s, kp, f in zip(STAMPS, kps, found)]
    _check(enc, enc.encode_many(STAMPS, kps, found), msgs)


def test_float32_fields_round_like_the_serialiser():
    # values that are not float32: both must round to nearest
    ts, T = typestore(), typestore().types
    enc = cdr.LaserScan("laser", 1, -math.pi / 3, math.pi / 3, 2 * math.pi / 1024, 0.028 / 1024, 0.028, 0.02, 5.6)
    msg = T["sensor_msgs/msg/LaserScan"](header=_header(ts, int(STAMPS[0]), "laser"), angle_min=-math.pi / 3,
                                         angle_max=math.pi / 3, angle_increment=2 * math.pi / 1024,
                                         time_increment=0.028 / 1024, scan_time=0.028, range_min=0.02, range_max=5.6,
                                         ranges=np.array([1.2345], np.float32), intensities=np.zeros(0, np.float32))
    assert enc.encode_many(STAMPS[:1], np.array([[1.2345]], np.float32))[0] == _ser(ts, msg)
