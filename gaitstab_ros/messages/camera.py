"""Message fields -> CoM core types, for any object with the message's fields (rclpy or rosbags messages).

The node's converters (``nodes/convert.py``, CoM section) call these, and the offline evaluation calls them
on rosbags messages, so the two cannot decode a depth image or a keypoint list differently. Every function
raises ValueError with a one-line reason on malformed input (the node counts it and carries on).
Stamps are kept as integer nanoseconds (exact: keypoints and depth are paired by stamp, and an output
copies its input's stamp).

:func:`feed` is the one way a camera message reaches a :class:`~gaitstab_ros.com.pipeline.ComPipeline` (the
node's callbacks, ``gaitstab evaluate com`` and the stability dataset builder all use it): decode, hand over,
and count a malformed message with ``pipeline.bad_input()``.
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from gaitstab_ros.com.depth import depth_to_metres
from gaitstab_ros.com.types import CameraIntrinsics, DepthFrame, KeypointFrame
from gaitstab_ros.stamps import stamp_ns  # noqa: F401  (re-exported: the CoM converters' stamp)

if TYPE_CHECKING:
    from gaitstab_ros.com.pipeline import ComPipeline, DetectionRecord

_DEPTH_BYTES = {"16UC1": 2, "mono16": 2, "32FC1": 4}
_COLOR_ENCODINGS = ("rgb8", "bgr8")


def _image_bytes(msg: Any, bytes_per_pixel: int) -> np.ndarray:
    """(H, W * bpp) uint8 view of an Image's data, with the row padding (``step``) removed."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ValueError(f"image has no pixels ({w}x{h})")
    if step < w * bytes_per_pixel:
        raise ValueError(f"image step {step} is shorter than a row ({w} px x {bytes_per_pixel} B)")
    raw = msg.data
    try:  # rclpy's array.array, bytes, and rosbags' ndarray all expose the buffer protocol: no copy
        data = np.frombuffer(raw, dtype=np.uint8)
    except (TypeError, ValueError):
        data = np.frombuffer(bytes(raw), dtype=np.uint8)
    if data.size < step * h:
        raise ValueError(f"image data has {data.size} bytes, {step * h} expected ({w}x{h}, step {step})")
    return data[: step * h].reshape(h, step)[:, : w * bytes_per_pixel]


def depth_from_msg(msg: Any) -> DepthFrame:
    """A ``sensor_msgs/Image`` depth image (16UC1 / mono16 millimetres, or 32FC1 metres) in metres."""
    enc = str(msg.encoding)
    if enc not in _DEPTH_BYTES:
        raise ValueError(f"depth image encoding {enc!r} is not one of {sorted(_DEPTH_BYTES)}")
    bpp = _DEPTH_BYTES[enc]
    rows = _image_bytes(msg, bpp)
    native = np.dtype(np.uint16 if bpp == 2 else np.float32)
    wire = native.newbyteorder(">" if msg.is_bigendian else "<")
    raw = np.ascontiguousarray(rows).view(wire).reshape(int(msg.height), int(msg.width)).astype(native, copy=False)
    return DepthFrame(stamp_ns(msg.header.stamp), depth_to_metres(raw, enc), str(msg.header.frame_id))


def rgb_from_msg(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/Image`` colour image (rgb8 / bgr8) as (H, W, 3) uint8 in RGB order."""
    enc = str(msg.encoding)
    if enc not in _COLOR_ENCODINGS:
        raise ValueError(f"colour image encoding {enc!r} is not one of {list(_COLOR_ENCODINGS)}")
    img = _image_bytes(msg, 3).reshape(int(msg.height), int(msg.width), 3)
    return np.ascontiguousarray(img[:, :, ::-1] if enc == "bgr8" else img)


def intrinsics_from_msg(msg: Any) -> CameraIntrinsics:
    """``sensor_msgs/CameraInfo`` -> :class:`CameraIntrinsics` (from ``k``; distortion ignored)."""
    k = np.asarray(msg.k, dtype=float).reshape(-1)
    if k.size != 9:
        raise ValueError(f"camera_info k has {k.size} values, 9 expected")
    return CameraIntrinsics(fx=float(k[0]), fy=float(k[4]), cx=float(k[2]), cy=float(k[5]),
                            width=int(msg.width), height=int(msg.height), frame_id=str(msg.header.frame_id))


def keypoints_from_msg(msg: Any) -> KeypointFrame:
    """``gaitstab_msgs/BodyKeypoints`` -> :class:`KeypointFrame` (non-finite pixels get confidence 0)."""
    kps = list(msg.keypoints)
    names = tuple(str(k.name) for k in kps)
    uv = np.array([(float(k.u), float(k.v)) for k in kps], dtype=float).reshape(-1, 2)
    conf = np.array([float(k.confidence) for k in kps], dtype=float)
    bad = ~np.all(np.isfinite(uv), axis=1) | ~np.isfinite(conf)
    conf[bad] = 0.0
    return KeypointFrame(stamp_ns(msg.header.stamp), int(msg.image_width), int(msg.image_height), names, uv,
                         np.clip(conf, 0.0, 1.0), str(msg.header.frame_id))


# ---------------------------------------------------------------------------------------------- the feed
class CameraInput(str, Enum):
    """The CoM estimator's camera inputs (what :func:`feed` decodes a message as)."""

    CAMERA_INFO = "camera_info"  # sensor_msgs/CameraInfo of the depth camera
    DEPTH = "depth"  # sensor_msgs/Image, depth registered to the colour image
    KEYPOINTS = "keypoints"  # gaitstab_msgs/BodyKeypoints


class Fed(NamedTuple):
    """What :func:`feed` did with one message."""

    records: list[DetectionRecord]  # what became of the keypoint frames it completed (camera_info: none)
    error: ValueError | None  # why it could not be used (then counted as bad input), None if it was


def feed(pipeline: ComPipeline, kind: CameraInput | str, msg: Any) -> Fed:
    """Decode ``msg``, a message of input ``kind``, and hand it to ``pipeline`` (``set_camera_info``,
    ``add_depth`` or ``add_keypoints``).

    A malformed message — the decoders' ValueError, with its reason — is counted once with
    ``pipeline.bad_input()`` and returned in :attr:`Fed.error` (for the node's log), never raised; a ValueError
    from the pipeline is counted the same way. Any other exception is a bug, not bad data, and propagates: the
    offline tools stop on it, the node's callbacks count and log it as a last resort (a node never dies on
    input). ``kind`` is a :class:`CameraInput` or its value; an unknown one raises ValueError (before anything
    is counted)."""
    kind = CameraInput(kind)
    try:
        if kind is CameraInput.CAMERA_INFO:
            pipeline.set_camera_info(intrinsics_from_msg(msg))
            return Fed([], None)
        if kind is CameraInput.DEPTH:
            return Fed(pipeline.add_depth(depth_from_msg(msg)), None)
        return Fed(pipeline.add_keypoints(keypoints_from_msg(msg)), None)
    except ValueError as exc:
        pipeline.bad_input()
        return Fed([], exc)
