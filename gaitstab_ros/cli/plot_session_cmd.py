"""``gaitstab plot-session BAG --out PNG``: a simulated session at a glance.

Top-down view (base_link) of the true shanks, feet, CoM and a few bases of support; time series of the
CoM and legs along x, the signed CoM–BoS distance with the label thresholds and the Fall Risk frames,
and the gait phase. Reads the ``/ground_truth/*`` topics written by ``gaitstab simulate``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "plot-session"
HELP = "draw a simulated session: top-down view and time series"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="a bag written by gaitstab simulate")
    parser.add_argument("--out", type=Path, required=True, help="PNG file to write")
    parser.add_argument("--start", type=float, default=0.0, help="first second to draw (default 0)")
    parser.add_argument("--seconds", type=float, default=None, help="how many seconds to draw (default all)")


def _foot_size(bag: Path) -> tuple[float, float]:
    """Foot length and width [m] from the manifest beside the bag, else a typical adult's."""
    from gaitstab_ros.sim.profiles import Body

    man = bag.parent / "manifest.json"
    if man.is_file():
        try:
            for s in json.loads(man.read_text())["subjects"]:
                if s.get("bag") == bag.name:
                    b = Body(**s["subject"]["body"])
                    return b.foot_length, b.foot_width
        except (KeyError, ValueError, TypeError):
            pass
    b = Body()
    return b.foot_length, b.foot_width


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from gaitstab_ros.bag import BagError, BagReader
    from gaitstab_ros.cli import CliError
    from gaitstab_ros.sim.session import GT_COM, GT_FEET, GT_GAIT, GT_MARGIN
    from gaitstab_ros.gait.margins import LabelThresholds, base_of_support

    try:
        with BagReader(args.bag) as bag:
            missing = {GT_GAIT, GT_COM, GT_MARGIN, GT_FEET} - set(bag.topics())
            if missing:
                raise CliError(f"{args.bag} has no {', '.join(sorted(missing))}: not a simulated session")
            rows: dict[str, dict[int, object]] = {GT_GAIT: {}, GT_COM: {}, GT_MARGIN: {}, GT_FEET: {}}
            for raw, msg in bag.decoded(list(rows)):
                rows[raw.topic][raw.timestamp] = msg
    except BagError as exc:
        raise CliError(str(exc)) from None
    stamps = sorted(set(rows[GT_GAIT]) & set(rows[GT_COM]) & set(rows[GT_MARGIN]) & set(rows[GT_FEET]))
    if not stamps:
        raise CliError(f"{args.bag}: no ground-truth frames")
    t = (np.array(stamps) - stamps[0]) * 1e-9
    sel = t >= args.start
    if args.seconds is not None:
        sel &= t < args.start + args.seconds
    idx = np.flatnonzero(sel)
    if len(idx) == 0:
        raise CliError("no frames in the chosen time window")
    g = [rows[GT_GAIT][stamps[i]] for i in idx]
    c = [rows[GT_COM][stamps[i]] for i in idx]
    m = [rows[GT_MARGIN][stamps[i]] for i in idx]
    f = [rows[GT_FEET][stamps[i]] for i in idx]
    t = t[idx]
    legs = np.array([[[x.left.x, x.left.y], [x.right.x, x.right.y]] for x in g])
    phase = np.array([x.phase for x in g])
    com = np.array([[x.x, x.y] for x in c])
    margin = np.array([x.point.x for x in m])
    label = np.array([x.point.y for x in m]) > 0.5
    feet = np.array([[[p.position.x, p.position.y] for p in x.poses] for x in f])
    heading = np.array([[2 * np.arctan2(p.orientation.z, p.orientation.w) for p in x.poses] for x in f])
    fl, fw = _foot_size(args.bag)
    th = LabelThresholds()

    fig = plt.figure(figsize=(14, 9))
    gs = fig.add_gridspec(4, 2, width_ratios=[1, 2.2])
    ax_top = fig.add_subplot(gs[:, 0])
    ax_top.plot(legs[:, 0, 1], legs[:, 0, 0], ".", ms=1.5, color="tab:blue", label="left shank")
    ax_top.plot(legs[:, 1, 1], legs[:, 1, 0], ".", ms=1.5, color="tab:red", label="right shank")
    ax_top.plot(com[:, 1], com[:, 0], "-", lw=0.6, color="k", label="CoM")
    for i in np.linspace(0, len(t) - 1, 12).astype(int):
        bos = base_of_support(int(phase[i]), feet[i, 0], feet[i, 1], fl, fw, heading[i, 0], heading[i, 1])
        closed = np.vstack([bos, bos[:1]])
        ax_top.plot(closed[:, 1], closed[:, 0], "-", lw=0.8, color="tab:red" if label[i] else "tab:green")
        ax_top.plot(com[i, 1], com[i, 0], "o", ms=3, color="k")
    ax_top.plot([0.0], [-0.25], "^", color="tab:purple", ms=8, label="LRF")
    ax_top.set_xlabel("y [m] (base_link, left +)")
    ax_top.set_ylabel("x [m] (base_link, forward +)")
    ax_top.invert_xaxis()  # seen from above with the rollator ahead: left on the left
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.legend(loc="lower left", fontsize=8)
    ax_top.set_title(f"{args.bag.name}: top-down (BoS green Safe, red Fall Risk)")

    ax1 = fig.add_subplot(gs[0, 1])
    ax1.plot(t, legs[:, 0, 0], color="tab:blue", lw=0.8, label="left shank x")
    ax1.plot(t, legs[:, 1, 0], color="tab:red", lw=0.8, label="right shank x")
    ax1.plot(t, com[:, 0], color="k", lw=1.0, label="CoM x")
    ax1.set_ylabel("x [m]")
    ax1.legend(loc="upper right", fontsize=7, ncol=3)
    ax2 = fig.add_subplot(gs[1, 1], sharex=ax1)
    ax2.plot(t, legs[:, 0, 1], color="tab:blue", lw=0.8)
    ax2.plot(t, legs[:, 1, 1], color="tab:red", lw=0.8)
    ax2.plot(t, com[:, 1], color="k", lw=1.0)
    ax2.set_ylabel("y [m]")
    ax3 = fig.add_subplot(gs[2, 1], sharex=ax1)
    ax3.plot(t, margin, color="k", lw=0.8, label="CoM–BoS signed distance")
    ax3.axhline(th.double_support, color="tab:orange", lw=0.8, ls="--", label="threshold DS")
    ax3.axhline(th.single_support, color="tab:purple", lw=0.8, ls="--", label="threshold SS")
    lo, hi = float(np.nanmin(margin)), float(np.nanmax(margin))
    ax3.fill_between(t, lo, hi, where=label, color="tab:red", alpha=0.25, lw=0, label="Fall Risk")
    ax3.set_ylabel("margin [m]")
    ax3.legend(loc="lower right", fontsize=7, ncol=4)
    ax4 = fig.add_subplot(gs[3, 1], sharex=ax1)
    ax4.step(t, phase, where="post", color="k", lw=0.8)
    ax4.set_yticks([0, 1, 2, 3], ["L DS", "L st / R sw", "R DS", "R st / L sw"])
    ax4.set_xlabel("time [s]")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    plt.close(fig)
    print(f"wrote {args.out} ({len(t)} frames, {label.mean():.1%} Fall Risk)")
    return 0
