"""tf2_msgs/TFMessage fields -> transforms for :mod:`gaitstab_ros.extrinsics` (sensor poses from /tf_static)."""

from __future__ import annotations

from typing import Any


def static_transforms_from_msg(msg: Any) -> list[tuple[str, str, tuple[float, float, float],
                                                       tuple[float, float, float, float]]]:
    """A TFMessage's transforms as ``(parent, child, (x, y, z) [m], (qx, qy, qz, qw))``, unchecked (the core's
    :func:`gaitstab_ros.extrinsics.check_transform` accepts or rejects each)."""
    out = []
    for t in msg.transforms:
        tr, q = t.transform.translation, t.transform.rotation
        out.append((str(t.header.frame_id), str(t.child_frame_id), (float(tr.x), float(tr.y), float(tr.z)),
                    (float(q.x), float(q.y), float(q.z), float(q.w))))
    return out
