"""CDR payloads of the messages the simulator writes, packed directly (no rosbags message objects).

Building a rosbags message object and serialising it costs tens of microseconds, and a simulated minute has
about 18,000 messages. Here all messages of one topic are packed at once: each message type's layout is a
numpy record type whose field offsets follow the CDR rules, the records are filled column by column, and
every record's bytes are one message. The frame ids (and keypoint names) are fixed per encoder, so every
layout is static.

The rules are those of little-endian CDR as rosbags (and the ROS 2 rmw) write it: a 4-byte encapsulation
header, then the fields in definition order, each primitive aligned to its size (at most 8) counted from the
end of that header; a string is a uint32 length (including the terminating NUL) followed by its bytes and
the NUL; a sequence is a uint32 count followed by its elements; a fixed array is just its elements; nested
messages are inlined. ``tests/unit/test_sim_cdr.py`` checks every encoder against
``typestore().serialize_cdr`` and ``scripts/compare_bags.py`` compares whole bags.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian

# struct-like codes -> (numpy type, size = alignment)
_TYPES = {"?": ("?", 1), "B": ("u1", 1), "I": ("<u4", 4), "i": ("<i4", 4), "f": ("<f4", 4), "d": ("<f8", 8)}


class Layout:
    """One message type's CDR layout as a numpy record type (the encapsulation header included).

    ``fields``: (name, code) in definition order; a code is a type with an optional count (``"I"``,
    ``"4d"``: four float64, aligned as one), or ``"12s"``: raw bytes (a string's characters and NUL after its
    length), not aligned.
    """

    def __init__(self, fields: Sequence[tuple[str, str]]):
        names, formats, offsets = ["encapsulation"], ["S4"], [0]
        off = 0  # from the end of the encapsulation header
        for name, code in fields:
            kind, n = code[-1], int(code[:-1] or 1)
            if kind == "s":
                fmt, size = f"S{n}", 1
            else:
                fmt, size = _TYPES[kind]
                fmt = fmt if n == 1 else (fmt, (n,))
            off += -off % size
            names.append(name)
            formats.append(fmt)
            offsets.append(4 + off)
            off += n * size
        self.dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": 4 + off})

    def records(self, n: int) -> np.ndarray:
        """``n`` zeroed records (padding stays zero) with the encapsulation header set."""
        rec = np.zeros(n, dtype=self.dtype)
        rec["encapsulation"] = ENCAPSULATION
        return rec

    @staticmethod
    def payloads(rec: np.ndarray) -> list[bytes]:
        """The bytes of every record: one CDR message each."""
        buf, size = rec.tobytes(), rec.dtype.itemsize
        return [buf[i:i + size] for i in range(0, len(buf), size)]


def _string(name: str, text: str) -> tuple[list[tuple[str, str]], dict[str, object]]:
    """Layout fields and values of a fixed string field ``name``."""
    data = text.encode()
    return [(f"{name}_len", "I"), (name, f"{len(data) + 1}s")], {f"{name}_len": len(data) + 1, name: data}


class _Stamped:
    """A message that starts with a ``std_msgs/Header`` in one fixed frame; ``fields`` follow the header.

    ``constants``: values of fields that are the same in every message.
    """

    msgtype = ""

    def __init__(self, frame: str, fields: Sequence[tuple[str, str]], constants: dict | None = None):
        frame_fields, self._constants = _string("frame_id", frame)
        self._constants.update(constants or {})
        self.layout = Layout([("sec", "i"), ("nanosec", "I"), *frame_fields, *fields])

    def _records(self, stamps_ns: Sequence[int]) -> np.ndarray:
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        rec = self.layout.records(len(stamps))
        rec["sec"], rec["nanosec"] = np.divmod(stamps, 1_000_000_000)
        for name, value in self._constants.items():
            rec[name] = value
        return rec


class LaserScan(_Stamped):
    """``sensor_msgs/msg/LaserScan`` with fixed scanner parameters and no intensities."""

    msgtype = "sensor_msgs/msg/LaserScan"
    _PARAMS = ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time", "range_min", "range_max")

    def __init__(self, frame: str, beams: int, angle_min: float, angle_max: float, angle_increment: float,
                 time_increment: float, scan_time: float, range_min: float, range_max: float):
        params = dict(zip(self._PARAMS, (angle_min, angle_max, angle_increment, time_increment, scan_time,
                                         range_min, range_max)))
        super().__init__(frame, [*((p, "f") for p in self._PARAMS), ("n_ranges", "I"), ("ranges", f"{beams}f"),
                                 ("n_intensities", "I")], {**params, "n_ranges": beams, "n_intensities": 0})

    def encode_many(self, stamps_ns: Sequence[int], ranges: np.ndarray) -> list[bytes]:
        """``ranges`` (S, beams) float32."""
        rec = self._records(stamps_ns)
        rec["ranges"] = ranges
        return self.layout.payloads(rec)


class Image(_Stamped):
    """``sensor_msgs/msg/Image`` of fixed size and encoding (little endian data)."""

    msgtype = "sensor_msgs/msg/Image"

    def __init__(self, frame: str, height: int, width: int, encoding: str, step: int):
        enc_fields, enc = _string("encoding", encoding)
        self._size = step * height
        super().__init__(frame, [("height", "I"), ("width", "I"), *enc_fields, ("is_bigendian", "B"), ("step", "I"),
                                 ("n_data", "I"), ("data", f"{self._size}B")],
                         {"height": height, "width": width, **enc, "is_bigendian": 0, "step": step,
                          "n_data": self._size})

    def encode_many(self, stamps_ns: Sequence[int], images: np.ndarray) -> list[bytes]:
        """``images`` (S, ...): ``step * height`` bytes per image (in memory order)."""
        rec = self._records(stamps_ns)
        rec["data"] = np.ascontiguousarray(images).view(np.uint8).reshape(len(rec), self._size)
        return self.layout.payloads(rec)


class CameraInfo(_Stamped):
    """``sensor_msgs/msg/CameraInfo`` of an undistorted pinhole camera (plumb_bob, d = 0), no binning / ROI."""

    msgtype = "sensor_msgs/msg/CameraInfo"

    def __init__(self, frame: str, width: int, height: int, fx: float, fy: float, cx: float, cy: float):
        model_fields, model = _string("distortion_model", "plumb_bob")
        super().__init__(frame, [("height", "I"), ("width", "I"), *model_fields, ("n_d", "I"), ("d", "5d"),
                                 ("k", "9d"), ("r", "9d"), ("p", "12d"), ("binning_x", "I"), ("binning_y", "I"),
                                 ("roi_x_offset", "I"), ("roi_y_offset", "I"), ("roi_height", "I"),
                                 ("roi_width", "I"), ("roi_do_rectify", "?")],
                         {"height": height, "width": width, **model, "n_d": 5,
                          "k": (fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0), "r": np.eye(3).ravel(),
                          "p": (fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0)})

    def encode_many(self, stamps_ns: Sequence[int]) -> list[bytes]:
        return self.layout.payloads(self._records(stamps_ns))


_LEG = (("x", "d"), ("y", "d"), ("vx", "d"), ("vy", "d"), ("position_covariance", "4d"), ("visible", "?"))


class GaitState(_Stamped):
    """``gaitstab_msgs/msg/GaitState``: two ``LegState`` (zero covariance), phase, one-hot probabilities."""

    msgtype = "gaitstab_msgs/msg/GaitState"

    def __init__(self, frame: str):
        legs = [(f"{side}_{name}", code) for side in ("left", "right") for name, code in _LEG]
        super().__init__(frame, [*legs, ("phase", "B"), ("phase_probabilities", "4f"), ("status", "B"),
                                 ("session_id", "I")])

    def encode_many(self, stamps_ns: Sequence[int], position: np.ndarray, velocity: np.ndarray,
                    visible: np.ndarray, phase: np.ndarray, status: int = 0) -> list[bytes]:
        """Per message: legs' ``position`` / ``velocity`` (S, 2, 2) [left, right] x (x, y), ``visible`` (S, 2),
        ``phase`` (S,); the phase probabilities are 1 for ``phase``, 0 otherwise."""
        rec = self._records(stamps_ns)
        for k, side in enumerate(("left", "right")):
            rec[f"{side}_x"], rec[f"{side}_y"] = position[:, k, 0], position[:, k, 1]
            rec[f"{side}_vx"], rec[f"{side}_vy"] = velocity[:, k, 0], velocity[:, k, 1]
            rec[f"{side}_visible"] = visible[:, k]
        rec["phase"] = phase
        rec["phase_probabilities"] = np.arange(4) == np.asarray(phase)[:, None]
        rec["status"] = status
        return self.layout.payloads(rec)


class CenterOfMass(_Stamped):
    """``gaitstab_msgs/msg/CenterOfMass`` with zero covariance."""

    msgtype = "gaitstab_msgs/msg/CenterOfMass"

    def __init__(self, frame: str):
        super().__init__(frame, [("x", "d"), ("y", "d"), ("v", "d"), ("omega", "d"), ("covariance", "16d"),
                                 ("measured", "?"), ("time_since_measurement", "d"), ("status", "B"),
                                 ("session_id", "I")])

    def encode_many(self, stamps_ns: Sequence[int], x: np.ndarray, y: np.ndarray, v: np.ndarray, omega: float = 0.0,
                    measured: bool = True, time_since_measurement: float = 0.0, status: int = 0) -> list[bytes]:
        rec = self._records(stamps_ns)
        rec["x"], rec["y"], rec["v"], rec["omega"] = x, y, v, omega
        rec["measured"], rec["time_since_measurement"], rec["status"] = measured, time_since_measurement, status
        return self.layout.payloads(rec)


class PointStamped(_Stamped):
    """``geometry_msgs/msg/PointStamped``."""

    msgtype = "geometry_msgs/msg/PointStamped"

    def __init__(self, frame: str):
        super().__init__(frame, [("point", "3d")])

    def encode_many(self, stamps_ns: Sequence[int], points: np.ndarray) -> list[bytes]:
        """``points`` (S, 3)."""
        rec = self._records(stamps_ns)
        rec["point"] = points
        return self.layout.payloads(rec)


class PoseStamped(_Stamped):
    """``geometry_msgs/msg/PoseStamped``; a pose is (x, y, z, qx, qy, qz, qw)."""

    msgtype = "geometry_msgs/msg/PoseStamped"

    def __init__(self, frame: str):
        super().__init__(frame, [("pose", "7d")])

    def encode_many(self, stamps_ns: Sequence[int], poses: np.ndarray) -> list[bytes]:
        """``poses`` (S, 7)."""
        rec = self._records(stamps_ns)
        rec["pose"] = poses
        return self.layout.payloads(rec)


class PoseArray(_Stamped):
    """``geometry_msgs/msg/PoseArray`` of a fixed number of poses, each (x, y, z, qx, qy, qz, qw)."""

    msgtype = "geometry_msgs/msg/PoseArray"

    def __init__(self, frame: str, n_poses: int):
        super().__init__(frame, [("n_poses", "I"), ("poses", f"{7 * n_poses}d")], {"n_poses": n_poses})
        self._n = n_poses

    def encode_many(self, stamps_ns: Sequence[int], poses: np.ndarray) -> list[bytes]:
        """``poses`` (S, n_poses, 7)."""
        rec = self._records(stamps_ns)
        rec["poses"] = np.asarray(poses).reshape(len(rec), 7 * self._n)
        return self.layout.payloads(rec)


class BodyKeypoints(_Stamped):
    """``gaitstab_msgs/msg/BodyKeypoints`` with either all of a fixed list of keypoint names or none."""

    msgtype = "gaitstab_msgs/msg/BodyKeypoints"

    def __init__(self, frame: str, image_width: int, image_height: int, names: Sequence[str]):
        fields: list[tuple[str, str]] = []
        values: dict[str, object] = {}
        for i, name in enumerate(names):
            name_fields, name_value = _string(f"name{i}", name)
            fields += [*name_fields, (f"u{i}", "f"), (f"v{i}", "f"), (f"confidence{i}", "f")]
            values.update(name_value)
        size = {"image_width": image_width, "image_height": image_height}
        head = [("image_width", "I"), ("image_height", "I"), ("n_keypoints", "I")]
        super().__init__(frame, head + fields, {**size, "n_keypoints": len(names), **values})
        self._none = _Stamped(frame, head, {**size, "n_keypoints": 0})
        self._k = len(names)

    def encode_many(self, stamps_ns: Sequence[int], keypoints: np.ndarray, found: np.ndarray) -> list[bytes]:
        """``keypoints`` (S, K, 3) rows u, v, confidence in the order of ``names``; where ``found`` (S,) is
        False, the message has no keypoints."""
        rec = self._records(stamps_ns)
        for i in range(self._k):
            rec[f"u{i}"], rec[f"v{i}"], rec[f"confidence{i}"] = keypoints[:, i, 0], keypoints[:, i, 1], keypoints[:, i, 2]
        out = self.layout.payloads(rec)
        lost = np.flatnonzero(~np.asarray(found, dtype=bool))
        if len(lost):
            for i, data in zip(lost, Layout.payloads(self._none._records(np.asarray(stamps_ns)[lost]))):
                out[i] = data
        return out
