"""The leg tracker's command-line tools: evaluate legs, bench legs, evaluate legs-real (smoke tests)."""

import json
from dataclasses import replace

import pytest

from gaitstab_ros.cli import main


@pytest.fixture(scope="module")
def sim_bags(tmp_path_factory):
    from gaitstab_ros.sim.profiles import make_subject
    from gaitstab_ros.sim.session import SensorSetup, simulate_session

    root = tmp_path_factory.mktemp("legs_cli")
    simulate_session(make_subject("T", "healthy"), 4.0, 9, root / "bags" / "walk",
                     setup=replace(SensorSetup(), camera_enabled=False))
    return root


def test_evaluate_legs_writes_both_methods(sim_bags, capsys):
    out = sim_bags / "scores.json"
    assert main(["evaluate", "legs", "--bags", str(sim_bags / "bags"), "--json", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "IMM-PF + JPDA" in text and "NN-KF + rule" in text and "confusion" in text
    res = json.loads(out.read_text())
    for method in ("tracker", "baseline"):
        assert res[method]["frames"] > 100 and 0 <= res[method]["phase_accuracy_all"] <= 1
        assert len(res[method]["confusion"]) == 4
    assert res["config"]["particles_per_mode"] >= 8


def test_evaluate_legs_errors_are_one_line(tmp_path, capsys):
    assert main(["evaluate", "legs", "--bags", str(tmp_path / "nothing")]) == 2
    assert main(["evaluate", "legs", "--bags", str(tmp_path), "--set", "particle_per_mode=3"]) == 2
    err = capsys.readouterr().err
    assert "no such folder" in err and "did you mean 'particles_per_mode'" in err and "Traceback" not in err


def test_bench_legs_runs_small(sim_bags, capsys):
    out = sim_bags / "bench.json"
    assert main(["bench", "legs", "--beams", "512", "--scans", "30", "--particles", "16",
                 "--bags", str(sim_bags / "bags"), "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["latency"][0]["beams"] == 512 and res["latency"][0]["median_ms"] > 0
    assert res["particles"][0]["particles_per_mode"] == 16
    assert "load average" in capsys.readouterr().out


# -- evaluate legs --real: the tracker against person positions in a recorded bag -------------------------------

def _person_bag(path, ros1: bool, n: int = 40):
    """A walk behind the rollator as scans of two legs (config/leg_tracker.yaml's laser pose) with the person's
    position (mean of the legs) as truth in the laser frame, for every other scan, stamped 20 ms after it:
    a ROS 2 mcap bag with a PoseArray, or a ROS 1 bag with leg_tracker/msg/PersonArray defined in the bag."""
    import math

    import numpy as np
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from gaitstab_ros.lab.legs.synthetic import synthetic_walk, walk_scans

    laser_xy, yaw = (-0.25, 0.0), math.pi
    walk = synthetic_walk(duration=n / 10.0, rate=10.0, t0=100.0)
    scans = walk_scans(walk, laser_xy=laser_xy, laser_yaw=yaw)
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_JAZZY)
    store.register(get_types_from_msg("geometry_msgs/Pose pose\nuint32 id\n", "leg_tracker/msg/Person"))
    store.register(get_types_from_msg("std_msgs/Header header\nleg_tracker/Person[] people\n",
                                      "leg_tracker/msg/PersonArray"))
    T = store.types

    def header(t, frame):
        kw = dict(stamp=T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id=frame)
        return T["std_msgs/msg/Header"](**kw, **({"seq": 0} if ros1 else {}))

    def pose(xy):
        return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(xy[0]), y=float(xy[1]), z=0.0),
                                           orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))

    truth_type = "leg_tracker/msg/PersonArray" if ros1 else "geometry_msgs/msg/PoseArray"
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    if ros1:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    c, s = math.cos(yaw), math.sin(yaw)
    with writer as w:
        cs = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
        ct = w.add_connection("/people", truth_type, typestore=store)
        for k, scan in enumerate(scans):
            t_ns = int(round(scan.stamp * 1e9))
            msg = T["sensor_msgs/msg/LaserScan"](
                header=header(scan.stamp, "laser"), angle_min=scan.angle_min, angle_max=scan.angle_max,
                angle_increment=scan.angle_increment, time_increment=0.0, scan_time=0.1, range_min=scan.range_min,
                range_max=scan.range_max, ranges=np.asarray(scan.ranges, np.float32),
                intensities=np.zeros(0, np.float32))
            w.write(cs, t_ns, ser(msg, "sensor_msgs/msg/LaserScan"))
            if k % 2:
                continue
            d = 0.5 * (walk.left[k] + walk.right[k]) - np.array(laser_xy)  # base_link -> laser frame
            in_laser = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
            hdr = header(scan.stamp + 0.02, "laser")
            if ros1:
                truth = T[truth_type](header=hdr, people=[T["leg_tracker/msg/Person"](pose=pose(in_laser), id=7)])
            else:
                truth = T[truth_type](header=hdr, poses=[pose(in_laser)])
            w.write(ct, t_ns + 20_000_000, ser(truth, truth_type))
    return len(scans)


@pytest.mark.parametrize("ros1", [False, True], ids=["ros2-posearray", "ros1-custom-personarray"])
def test_evaluate_legs_real_on_a_synthetic_bag(tmp_path, capsys, ros1):
    from gaitstab_ros.paths import config_dir

    bag = tmp_path / ("walk.bag" if ros1 else "walk")
    n = _person_bag(bag, ros1)
    out = tmp_path / "real.json"
    # truth every 0.2 s, 20 ms after its scan: the scans between are 80 ms from one, beyond 0.05 s
    assert main(["evaluate", "legs", "--real", str(bag), "--truth", "/people", "--truth-tolerance", "0.05",
                 "--params", str(config_dir() / "leg_tracker.yaml"), "--set", "particles_per_mode=32",
                 "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "CLEAR-MOT at 0.75 m: MOTA" in text and "within 0.30 m" in text
    r = json.loads(out.read_text())
    assert r["scan_topic"] == "/scan" and r["clock"] == "header stamps" and r["warnings"] == []
    assert r["scans"] == n and r["scored_scans"] == n // 2 and r["true_persons"] == n // 2
    m = r["clear_mot"]
    assert m["objects"] == n // 2 and m["id_switches"] == 0 and m["false_positives"] == 0
    assert m["mota"] >= 0.9 and m["motp_m"] < 0.1
    assert r["near"]["within"] >= 0.9 and r["near"]["rmse_m"] < 0.1
    assert r["track_ids"] >= 1 and r["restarts"] == r["track_ids"] - 1
    # a tighter time tolerance than the truth's 20 ms offset scores nothing
    assert main(["evaluate", "legs", "--real", str(bag), "--truth", "/people", "--truth-tolerance", "0.01",
                 "--params", str(config_dir() / "leg_tracker.yaml"), "--set", "particles_per_mode=8",
                 "--json", str(out)]) == 0
    assert json.loads(out.read_text())["scored_scans"] == 0


def test_evaluate_legs_real_errors_are_one_line(tmp_path, capsys):
    bag = tmp_path / "walk"
    _person_bag(bag, ros1=False, n=4)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag" * 50)
    cases = [(["--real", str(bag), "--truth", "/nope"], "no truth topic /nope"),
             (["--real", str(bag), "--truth", "/scan"], "holds no person positions"),
             (["--real", str(bag), "--truth", "/people", "--scan-topic", "/people"], "not a LaserScan"),
             (["--real", str(junk), "--truth", "/people"], "junk.bag"),
             (["--real", str(bag)], "needs --truth"),
             ([], "give --bags")]
    for extra, message in cases:
        assert main(["evaluate", "legs", *extra]) == 2, extra
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (extra, err)
