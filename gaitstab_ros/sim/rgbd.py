"""A Kinect-v1-like RGB-D camera on the rollator looking at the user's trunk, and a pose detector's keypoints.

Depth: registered to the colour camera (same optical frame pose), rendered at reduced resolution (default
80 x 60, one of the Kinect v1 depth modes) by ray casting ellipsoids (trunk, head, upper arms, forearms)
and planes (floor, corridor walls); 16UC1 millimetres, 0 where the sensor has no data (closer than
``range_min`` (0.5 m), beyond ``range_max`` (4 m), in the projector's shadow
beside depth edges, random holes). Noise grows with range squared (Khoshelham & Elberink 2012).

Keypoints: projected into the 640 x 480 colour image with per-keypoint correlated pixel noise (set in metres
on the body by ``DetectionNoise.keypoint_sigma``), misdetections (left/right swaps, jumps), misses, whole-frame
drop-outs in bursts, and points outside the image or too close reported as not detected (confidence 0,
u = v = 0, as OpenPose does). At close range the head is often cut off at the top of the image.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from gaitstab_ros.sim.profiles import DetectionNoise


@dataclass(frozen=True)
class CameraConfig:
    """Colour intrinsics (Kinect v1, 640 x 480), depth resolution, range, frame rate and timing noise."""

    width: int = 640
    height: int = 480
    fx: float = 585.0              # Kinect v1: 57 x 45 degree field of view at 640 x 480
    fy: float = 585.0
    cx: float = 319.5
    cy: float = 239.5
    depth_width: int = 80
    depth_height: int = 60
    range_min: float = 0.5            # Kinect v1 depth range [m]
    range_max: float = 4.0
    rate: float = 30.0
    stamp_jitter: float = 0.003      # [s] SD of the frame stamps
    frame_drop: float = 0.01         # chance a frame is not delivered
    hole_rate: float = 0.01          # random depth holes per pixel
    shadow: float = 0.6              # chance a pixel beside a depth edge is in the projector's shadow

    @property
    def depth_scale(self) -> float:
        return self.depth_width / self.width

    def depth_intrinsics(self) -> tuple[float, float, float, float]:
        """(fx, fy, cx, cy) of the reduced depth image (pixel-centre convention kept)."""
        s = self.depth_scale
        return self.fx * s, self.fy * s, (self.cx + 0.5) * s - 0.5, (self.cy + 0.5) * s - 0.5

    def as_dict(self) -> dict:
        return asdict(self)


# ----------------------------------------------------------------------------------------------------------
# Depth rendering
# ----------------------------------------------------------------------------------------------------------
class DepthRenderer:
    """Ray caster for one depth resolution: per-pixel ray products are computed once, frames in batches.

    Each object is only cast on the pixels it can cover in some frame of the batch (an ellipsoid: the union
    of its projected bounding boxes, one pixel wider; a plane: the rays pointing towards it); the others
    are misses anyway. The per-pixel arithmetic is the same as casting every pixel (the ray products are
    matrix products, which give each element the same value whichever rows are taken, as long as both
    factors keep at least two rows / columns).
    """

    def __init__(self, config: CameraConfig):
        self.config = config
        fx, fy, cx, cy = config.depth_intrinsics()
        u, v = np.meshgrid(np.arange(config.depth_width), np.arange(config.depth_height))
        d = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u, dtype=float)], axis=-1).reshape(-1, 3)
        self.dirs = d  # z = 1: the ray parameter is the depth along the optical axis
        self.dd = np.column_stack([d[:, 0] ** 2, d[:, 1] ** 2, d[:, 2] ** 2,
                                   2 * d[:, 0] * d[:, 1], 2 * d[:, 0] * d[:, 2], 2 * d[:, 1] * d[:, 2]])
        self._dirs32 = self.dirs.astype(np.float32)
        self._dd32 = self.dd.astype(np.float32)
        self._towards: dict[tuple, np.ndarray] = {}  # pixels facing a plane, by (normal, sign of d)

    def render(self, centres: np.ndarray, quadrics: np.ndarray, planes: np.ndarray) -> np.ndarray:
        """True depth (F, H, W) [m] of F frames, inf where nothing is hit.

        ``centres`` (F, K, 3) and ``quadrics`` (F, K, 3, 3): ellipsoids (x - c)^T Q (x - c) = 1 in the optical
        frame; ``planes`` (F, P, 4): rows n, d of n . x = d. Float32 throughout (depth noise is mm anyway).
        """
        f, k = centres.shape[:2]
        dd, dirs = self._dd32, self._dirs32
        best = np.full((len(dirs), f), np.inf, dtype=np.float32)
        pixels = self._ellipsoid_pixels(centres, quadrics)
        for j in range(k):
            q, c = quadrics[:, j], centres[:, j]
            rows = self._rows(pixels[j], f)
            if rows is not None and len(rows) == 0:
                continue
            q6 = np.stack([q[:, 0, 0], q[:, 1, 1], q[:, 2, 2], q[:, 0, 1], q[:, 0, 2], q[:, 1, 2]]).astype(np.float32)
            qc = np.einsum("fij,fj->if", q, c)
            cc = (np.einsum("fi,if->f", c, qc) - 1.0).astype(np.float32)
            sel = slice(None) if rows is None else rows
            A = dd[sel] @ q6  # > 0: Q is positive definite
            B = dirs[sel] @ qc.astype(np.float32)
            # t = (B - sqrt(B^2 - A cc)) / A, in place; a miss (negative discriminant) gives NaN, not kept
            disc = B * B
            disc -= A * cc
            with np.errstate(invalid="ignore"):
                np.sqrt(disc, out=disc)
            t = np.subtract(B, disc, out=B)
            t /= A
            self._nearest(best, sel, t)
        for j in range(planes.shape[1]):
            p = planes[:, j].astype(np.float32)
            rows = self._rows(self._plane_pixels(planes[:, j]), f)
            if rows is not None and len(rows) == 0:
                continue
            sel = slice(None) if rows is None else rows
            if f >= 2 and np.all(p[:, :3] == p[0, :3]):
                nd = (dirs[sel] @ p[:2, :3].T)[:, :1]  # the same normal in every frame: one column serves all
            else:
                nd = dirs[sel] @ p[:, :3].T
            with np.errstate(divide="ignore", invalid="ignore"):
                t = p[:, 3][None, :] / nd
            self._nearest(best, sel, t)
        return np.ascontiguousarray(best.T).reshape(f, self.config.depth_height, self.config.depth_width)

    @staticmethod
    def _nearest(best: np.ndarray, sel, t: np.ndarray) -> None:
        """best[sel] = min(best[sel], t) over the hits in front of the camera, t > 0 (NaN: a miss)."""
        part = best if isinstance(sel, slice) else best[sel]
        if (t <= 0).any():
            np.minimum(part, t, out=part, where=t > 0)
        else:
            np.fmin(part, t, out=part)  # the same without a mask: fmin skips the NaN
        if not isinstance(sel, slice):
            best[sel] = part

    def _rows(self, pixels: np.ndarray | None, frames: int) -> np.ndarray | None:
        """Pixel indices to cast (None: all); all when the matrix products would degenerate to vectors."""
        if pixels is None or frames < 2 or len(pixels) == 1 or len(pixels) > 0.9 * len(self.dirs):
            return None
        return pixels

    def _ellipsoid_pixels(self, c: np.ndarray, q: np.ndarray) -> list[np.ndarray | None]:
        """Per ellipsoid (c (F, K, 3), Q (F, K, 3, 3)): the pixels (flat indices) inside its projected
        bounding box in any frame, with a one-pixel margin; None where one reaches behind the image plane.

        The silhouette's extent in x/z solves (c_x - s c_z)^2 = n^T M n for the planes n = (1, 0, -s)
        through the camera tangent to the ellipsoid (M = Q^-1); likewise in y/z.
        """
        cfg = self.config
        fx, fy, cx, cy = cfg.depth_intrinsics()
        m = np.linalg.inv(q)
        cz = c[..., 2]
        a = cz * cz - m[..., 2, 2]
        b = c[..., :2] * cz[..., None] - m[..., :2, 2]                      # (F, K, 2): x, y
        disc = b * b - a[..., None] * (c[..., :2] ** 2 - m[..., [0, 1], [0, 1]])
        bounded = np.all((a > 0) & (cz > 0) & np.all(disc >= 0, axis=-1), axis=0)  # (K,)
        root = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            lo, hi = (b - root) / a[..., None], (b + root) / a[..., None]
        f_c, c_c = np.array([fx, fy]), np.array([cx, cy])
        lo, hi = np.floor(c_c + f_c * lo) - 1, np.ceil(c_c + f_c * hi) + 1   # pixel ranges (F, K, 2)
        u, v = np.arange(cfg.depth_width), np.arange(cfg.depth_height)
        cols = ((u >= lo[..., 0:1]) & (u <= hi[..., 0:1])).astype(np.float32)   # (F, K, W)
        rows = ((v >= lo[..., 1:2]) & (v <= hi[..., 1:2])).astype(np.float32)   # (F, K, H)
        boxes = rows.transpose(1, 2, 0) @ cols.transpose(1, 0, 2)               # (K, H, W): boxes per pixel
        return [np.flatnonzero(boxes[j]) if bounded[j] else None for j in range(c.shape[1])]

    def _plane_pixels(self, planes: np.ndarray) -> np.ndarray | None:
        """Pixels whose rays point towards planes (F, 4) (n . x = d) in some frame; None if the normals differ."""
        n, d = planes[:, :3], planes[:, 3]
        if not (np.all(n == n[0]) and (np.all(d > 0) or np.all(d < 0))):
            return None
        key = (*n[0].tolist(), bool(d[0] > 0))
        if key not in self._towards:
            self._towards[key] = np.flatnonzero((self.dirs @ n[0]) * np.sign(d[0]) > -1e-6)
        return self._towards[key]


def quadric(axes: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Q (..., 3, 3) of ellipsoids with orthonormal ``axes`` (..., 3, 3; columns) and semi-axes ``radii`` (..., 3)."""
    return np.einsum("...ij,...j,...kj->...ik", axes, 1.0 / np.asarray(radii) ** 2, axes)


def segment_frame(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal axes (..., 3, 3) with the first along p0 -> p1, and the segment lengths (...)."""
    d = p1 - p0
    length = np.maximum(np.linalg.norm(d, axis=-1), 1e-3)
    a = d / length[..., None]
    tmp = np.where((np.abs(a[..., 0]) < 0.9)[..., None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    b = np.cross(a, tmp)
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    c = np.cross(a, b)
    return np.stack([a, b, c], axis=-1), length


def depth_measure(true_depth: np.ndarray, config: CameraConfig, noise: DetectionNoise,
                  rng: np.random.Generator) -> np.ndarray:
    """16UC1 depth [mm] (..., H, W) from true depth [m]: range limits, noise ~ z^2, edge shadows, holes."""
    z = np.ascontiguousarray(true_depth, dtype=np.float32)
    valid = (z >= config.range_min) & (z <= config.range_max)  # False for inf
    zv = np.where(valid, z, np.float32(0.0))
    zn = rng.standard_normal(z.shape, dtype=np.float32)  # zn = zv + n sigma zv^2, computed in place
    zn *= np.float32(noise.depth_sigma)
    zn *= zv
    zn *= zv
    zn += zv
    # the projector sits beside the IR camera: pixels next to a depth edge lie in its shadow. Edges are
    # steps of more than 5 cm with no data read as 10 m; when every valid depth is more than 5 cm from 0 and
    # from 10 m, reading no data as 0 (zv) finds the same edges.
    if config.range_min > 0.05 and config.range_max < 9.95:
        zz = zv
    else:
        zz = np.where(valid, z, np.float32(10.0))
    step = np.subtract(zz[..., 1:], zz[..., :-1])
    edge = np.zeros(z.shape, dtype=bool)
    np.greater(np.abs(step, out=step), 0.05, out=edge[..., 1:])
    drop = ~valid
    shadow = np.zeros(z.shape, dtype=bool)
    shadow[edge] = rng.random(np.count_nonzero(edge)) < config.shadow  # one draw per edge pixel, in pixel order
    drop |= shadow
    n_holes = rng.binomial(z.size, config.hole_rate)
    drop.reshape(-1)[rng.integers(0, z.size, n_holes)] = True
    zn *= np.float32(1000.0)
    mm = np.clip(np.rint(zn, out=zn), 0, 65535, out=zn).astype(np.uint16)
    mm *= ~drop  # 0 where dropped
    return mm


# ----------------------------------------------------------------------------------------------------------
# Keypoints
# ----------------------------------------------------------------------------------------------------------
SWAP_PAIRS = (("left_shoulder", "right_shoulder"), ("left_hip", "right_hip"),
              ("left_elbow", "right_elbow"), ("left_wrist", "right_wrist"))


def project(points_cam: np.ndarray, config: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Colour-image pixels (K, 2) and depths (K,) of optical-frame points (K, 3).

    Pixels use the Keypoint.msg convention (origin at the top-left pixel's corner): the intrinsics put
    pixel centres at integers, hence the + 0.5.
    """
    z = points_cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = config.fx * points_cam[:, 0] / z + config.cx + 0.5
        v = config.fy * points_cam[:, 1] / z + config.cy + 0.5
    return np.column_stack([u, v]), z


class KeypointDetector:
    """Stateful detector noise for one subject: correlated pixel errors and drop-out bursts."""

    def __init__(self, names: tuple[str, ...], noise: DetectionNoise, config: CameraConfig,
                 rng: np.random.Generator):
        self.names = names
        self.noise = noise
        self.config = config
        self.rng = rng
        self.err = rng.standard_normal((len(names), 2))  # per-keypoint error state, unit variance [m-equivalent]
        burst = max(noise.dropout_burst * config.rate, 1.0)
        self.p_end = 1.0 / burst
        self.p_start = noise.dropout * self.p_end / max(1.0 - noise.dropout, 1e-6)
        self.lost = False

    def detect(self, points_cam: np.ndarray) -> tuple[list[tuple[str, float, float, float]], bool]:
        """Keypoints (name, u, v, confidence) for optical-frame points (K, 3); ``False`` if no person found."""
        uvc, found = self.detect_frames(points_cam[None])
        if not found[0]:
            return [], False
        return [(name, u, v, c) for name, (u, v, c) in zip(self.names, uvc[0].tolist())], True

    def detect_frames(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``detect`` for F consecutive frames (F, K, 3): rows (u, v, confidence) (F, K, 3) and found (F,).

        Keypoints not detected are (0, 0, 0); so is every row of a frame without a person. The frames draw
        their random numbers one after the other, as F calls of ``detect`` would; the arithmetic on them
        is done for all frames at once afterwards.
        """
        rng, nz, cfg = self.rng, self.noise, self.config
        f, k = points_cam.shape[:2]
        idx = {n: i for i, n in enumerate(self.names)}
        found = np.zeros(f, dtype=bool)
        err = np.empty((f, k, 2))
        conf = np.zeros((f, k))
        missed = np.zeros((f, k), dtype=bool)
        swaps: list[tuple[int, int, int]] = []   # (frame, keypoint, keypoint)
        jumps: list[tuple[int, int, np.ndarray]] = []  # (frame, keypoint, pixel shift)
        # AR(1) errors with a 3-frame correlation: detectors jitter, but not independently per frame
        rho = 0.7
        for i in range(f):
            self.lost = (rng.random() >= self.p_end) if self.lost else (rng.random() < self.p_start)
            self.err = rho * self.err + math.sqrt(1 - rho * rho) * rng.standard_normal(self.err.shape)
            err[i] = self.err
            if self.lost:
                continue
            found[i] = True
            conf[i] = rng.beta(8, 2, size=k)
            missed[i] = rng.random(k) < nz.miss
            # misdetections: a left/right swap of a pair, or one keypoint jumping to another body part
            if rng.random() < nz.misdetection:
                a, b = SWAP_PAIRS[rng.integers(len(SWAP_PAIRS))]
                if a in idx and b in idx:
                    swaps.append((i, idx[a], idx[b]))
            if rng.random() < nz.misdetection:
                j = rng.integers(k)
                jumps.append((i, j, rng.normal(0.0, 60.0, size=2)))
        uv, z = project(points_cam.reshape(-1, 3), cfg)
        uv, z = uv.reshape(f, k, 2), z.reshape(f, k)
        px_sigma = nz.keypoint_sigma * cfg.fx / np.maximum(z, 0.1)
        uv = uv + err * px_sigma[..., None]
        conf = np.clip(conf, 0.05, 1.0)
        for i, ia, ib in swaps:
            uv[i, [ia, ib]] = uv[i, [ib, ia]]
            conf[i, [ia, ib]] *= 0.6
        for i, j, shift in jumps:
            uv[i, j] += shift
            conf[i, j] *= 0.5
        inside = (z > 0.3) & (uv[..., 0] >= 0) & (uv[..., 0] < cfg.width) & (uv[..., 1] >= 0) & (uv[..., 1] < cfg.height)
        detected = inside & ~missed & found[:, None]
        out = np.where(detected[..., None], np.concatenate([uv, conf[..., None]], axis=-1), 0.0)
        return out, found
