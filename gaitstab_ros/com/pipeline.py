"""The CoM estimator's whole per-message logic, shared by the ROS node and the offline evaluation.

Inputs, each as the core type the node's converters produce: camera intrinsics (``camera_info``), depth
images (metres), keypoint frames, and gait_state stamps. Keypoint frames and depth images are paired by
stamp (:class:`~gaitstab_ros.com.sync.StampMatcher`); each pair gives a CoM detection or a rejection
(:class:`~gaitstab_ros.com.measurement.ComMeasurer`) that goes to the tracker
(:class:`~gaitstab_ros.com.estimator.ComTracker`); every gait_state stamp gets one estimate.
Nothing here raises on bad data: it is counted in :attr:`ComPipeline.counters`. Messages come in through
:func:`gaitstab_ros.messages.camera.feed`, which decodes them and counts the malformed ones (:meth:`bad_input`).
"""

from __future__ import annotations

from dataclasses import dataclass

from gaitstab_ros.com.estimator import ComTracker
from gaitstab_ros.com.measurement import ComMeasurer, Rejection
from gaitstab_ros.com.sync import StampMatcher
from gaitstab_ros.com.types import CameraIntrinsics, ComCounters, ComEstimate, ComMeasurement, DepthFrame, KeypointFrame


@dataclass(frozen=True)
class DetectionRecord:
    """What became of one keypoint frame: its CoM detection (or why none) and the tracker's verdict."""

    stamp_ns: int
    measurement: ComMeasurement | None
    outcome: str  # a Rejection value, or an estimator Outcome value


class ComPipeline:
    """Matcher + measurer + tracker with shared counters."""

    def __init__(self, measurer: ComMeasurer, tracker: ComTracker, matcher: StampMatcher):
        self.measurer = measurer
        self.tracker = tracker
        self.matcher = matcher
        self.counters: ComCounters = tracker.counters
        self.camera_info: CameraIntrinsics | None = None
        self._resets_seen = 0

    # -- inputs ---------------------------------------------------------------------------------------
    def set_camera_info(self, K: CameraIntrinsics) -> None:
        self.camera_info = K

    def bad_input(self) -> None:
        """Count a message the node could not convert (wrong encoding, truncated data, ...)."""
        self.counters.rejected_bad_input += 1

    def add_keypoints(self, frame: KeypointFrame) -> list[DetectionRecord]:
        self.counters.keypoint_frames += 1
        return self._paired(self.matcher.add_a(frame.stamp_ns, frame))

    def add_depth(self, depth: DepthFrame) -> list[DetectionRecord]:
        self.counters.depth_frames += 1
        return self._paired(self.matcher.add_b(depth.stamp_ns, depth))

    def estimate(self, stamp_ns: int) -> ComEstimate:
        est = self.tracker.estimate(stamp_ns)
        self._sync_counters()
        return est

    # -- internals ------------------------------------------------------------------------------------
    def _paired(self, pair: tuple[KeypointFrame, DepthFrame] | None) -> list[DetectionRecord]:
        """The record of the pair a new input completed (none if it completed none), counters synced."""
        out = [] if pair is None else [self._process(*pair)]
        self._sync_counters()
        return out

    def _process(self, frame: KeypointFrame, depth: DepthFrame) -> DetectionRecord:
        K = self.camera_info
        if K is not None and depth.depth_m.shape != (K.height, K.width):
            self.counters.rejected_bad_input += 1
            return DetectionRecord(frame.stamp_ns, None, Rejection.BAD_INPUT.value)
        m = self.measurer.measure(frame, depth.depth_m, K)
        if isinstance(m, Rejection):
            if m is Rejection.FEW_POINTS:
                self.counters.rejected_few_points += 1
            else:
                self.counters.rejected_bad_input += 1
            return DetectionRecord(frame.stamp_ns, None, m.value)
        return DetectionRecord(frame.stamp_ns, m, self.tracker.add_measurement(m))

    def _sync_counters(self) -> None:
        self.counters.unpaired = self.matcher.unpaired_a + self.matcher.unpaired_b
        if self.counters.resets != self._resets_seen:  # the tracker saw time go backwards
            self._resets_seen = self.counters.resets
            self.matcher.clear()

