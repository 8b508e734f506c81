#!/usr/bin/env python3
"""Compare two bags (or two folders of bags) message by message; report the first difference.

Usage:
  .venv/bin/python scripts/compare_bags.py A B [--rtol 1e-9] [--all]

``A`` and ``B`` are ROS 2 bag directories, or folders holding bag directories (a dataset written by
``gaitstab simulate``: every bag found under A is compared with the one at the same relative path under B,
and ``manifest.json`` files are compared too).

Checks, per bag pair: the same topics with the same types and counts, then the messages in storage order:
the same topic, timestamp and CDR payload. By default payloads must be byte-identical. With ``--rtol`` a
payload that differs is decoded and compared field by field: integers, strings, bools and integer arrays
(e.g. 16UC1 depth pixels) must still be identical, floats may differ by at most ``rtol`` relative (NaN
equals NaN, inf equals inf of the same sign). The first difference is printed with the topic, message
index, timestamp and field path; ``--all`` goes on and counts all differing messages.

Exit status: 0 equal (within the tolerance), 1 different, 2 usage error.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.bag import BagReader  # noqa: E402


def find_bags(root: Path) -> list[Path]:
    """Bag directories (holding metadata.yaml) at or under ``root``, relative to it, sorted."""
    if (root / "metadata.yaml").is_file():
        return [Path(".")]
    return sorted(p.parent.relative_to(root) for p in root.rglob("metadata.yaml"))


# drawn anew each time a node starts (GaitState, CenterOfMass): two runs never share it
RANDOM_BY_DESIGN = {"session_id"}


def _fields(msg: Any) -> Iterator[tuple[str, Any]]:
    slots = getattr(msg, "__slots__", None)
    if slots is None and hasattr(msg, "__dataclass_fields__"):
        slots = list(msg.__dataclass_fields__)
    for name in slots or ():
        yield name, getattr(msg, name)


def _float_close(a: float, b: float, rtol: float) -> bool:
    if a == b:
        return True
    if math.isnan(a) and math.isnan(b):
        return True
    if not (math.isfinite(a) and math.isfinite(b)):
        return False
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def diff_values(a: Any, b: Any, rtol: float, path: str = "") -> str | None:
    """First field where ``a`` and ``b`` (decoded messages or values) differ beyond ``rtol``; None if none."""
    if type(a).__name__ != type(b).__name__:  # (each bag's reader has its own message classes)
        return f"{path}: type {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, np.ndarray):
        if a.shape != b.shape or a.dtype != b.dtype:
            return f"{path}: array {a.dtype}{a.shape} != {b.dtype}{b.shape}"
        if a.dtype.kind == "f":
            x, y = a.astype(float), b.astype(float)
            same = (x == y) | (np.isnan(x) & np.isnan(y))
            with np.errstate(invalid="ignore", over="ignore"):
                close = np.abs(x - y) <= rtol * np.maximum(np.abs(x), np.abs(y))
            bad = ~(same | (np.isfinite(x) & np.isfinite(y) & close))
        else:
            bad = a != b
        if bad.any():
            i = int(np.flatnonzero(bad.ravel())[0])
            return (f"{path}[{i}]: {a.ravel()[i]!r} != {b.ravel()[i]!r} "
                    f"({int(bad.sum())} of {a.size} elements differ)")
        return None
    if isinstance(a, float):
        return None if _float_close(a, b, rtol) else f"{path}: {a!r} != {b!r}"
    if isinstance(a, (int, str, bool, bytes)) or a is None:
        return None if a == b else f"{path}: {a!r} != {b!r}"
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = diff_values(x, y, rtol, f"{path}[{i}]")
            if d:
                return d
        return None
    fa, fb = dict(_fields(a)), dict(_fields(b))
    if not fa and not fb:
        return None if a == b else f"{path}: {a!r} != {b!r}"
    if list(fa) != list(fb):
        return f"{path}: fields {list(fa)} != {list(fb)}"
    for name in fa:
        if name in RANDOM_BY_DESIGN:
            continue
        d = diff_values(fa[name], fb[name], rtol, f"{path}.{name}" if path else name)
        if d:
            return d
    return None


def compare_bag(a: Path, b: Path, rtol: float | None, report_all: bool) -> tuple[bool, str]:
    """(equal, one-line summary) of two bag directories."""
    with BagReader(a) as ra, BagReader(b) as rb:
        ta, tb = ra.topics(), rb.topics()
        if set(ta) != set(tb):
            return False, f"topics differ: only in A {sorted(set(ta) - set(tb))}, only in B {sorted(set(tb) - set(ta))}"
        for name in sorted(ta):
            if ta[name].msgtype != tb[name].msgtype:
                return False, f"{name}: type {ta[name].msgtype} != {tb[name].msgtype}"
            if ta[name].count != tb[name].count:
                return False, f"{name}: count {ta[name].count} != {tb[name].count}"
        n = n_exact = n_close = 0
        first: str | None = None
        n_bad = 0
        per_topic: dict[str, int] = {}
        ia, ib = ra.messages(), rb.messages()
        for ma, mb in zip(ia, ib):
            k = per_topic.get(ma.topic, 0)
            per_topic[ma.topic] = k + 1
            n += 1
            problem = None
            if ma.topic != mb.topic or ma.timestamp != mb.timestamp:
                problem = (f"message {n - 1}: ({ma.topic}, t={ma.timestamp}) != ({mb.topic}, t={mb.timestamp})")
            elif ma.data == mb.data:
                n_exact += 1
            elif rtol is None:
                j = next(i for i, (x, y) in enumerate(zip(ma.data, mb.data)) if x != y) \
                    if len(ma.data) == len(mb.data) else None
                d = diff_values(ra.deserialize(ma), rb.deserialize(mb), 0.0)
                problem = (f"{ma.topic} #{k} t={ma.timestamp}: payload differs ("
                           + (f"first byte {j}" if j is not None else f"{len(ma.data)} != {len(mb.data)} bytes")
                           + (f"; {d}" if d else "") + ")")
            else:
                d = diff_values(ra.deserialize(ma), rb.deserialize(mb), rtol)
                if d:
                    problem = f"{ma.topic} #{k} t={ma.timestamp}: {d}"
                else:
                    n_close += 1
            if problem:
                n_bad += 1
                if first is None:
                    first = problem
                if not report_all:
                    break
        for rest in (ia, ib):
            for _ in rest:
                n_bad += 1
                first = first or "one bag has more messages"
    if first is not None:
        extra = f" ({n_bad} differing messages)" if report_all else ""
        return False, f"DIFFERENT: {first}{extra}"
    tol = f", {n_close} equal within rtol {rtol:g}" if n_close else ""
    return True, f"equal: {n} messages on {len(ta)} topics, {n_exact} byte-identical{tol}"


def compare_json(a: Path, b: Path) -> tuple[bool, str]:
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    if ja == jb:
        return True, "equal"
    for key in sorted(set(ja) | set(jb)):
        if ja.get(key) != jb.get(key):
            return False, f"DIFFERENT at key {key!r}"
    return False, "DIFFERENT"


def main() -> int:
    ap = argparse.ArgumentParser(description="compare two bags (or folders of bags) message by message")
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--rtol", type=float, default=None,
                    help="accept float fields within this relative tolerance (integers stay exact)")
    ap.add_argument("--all", action="store_true", help="count every differing message, not just the first")
    args = ap.parse_args()
    bags_a, bags_b = find_bags(args.a), find_bags(args.b)
    if not bags_a:
        print(f"no bags under {args.a}", file=sys.stderr)
        return 2
    ok = True
    if set(bags_a) != set(bags_b):
        print(f"DIFFERENT bag sets: only in A {sorted(map(str, set(bags_a) - set(bags_b)))}, "
              f"only in B {sorted(map(str, set(bags_b) - set(bags_a)))}")
        ok = False
    for rel in sorted(set(bags_a) & set(bags_b)):
        same, text = compare_bag(args.a / rel, args.b / rel, args.rtol, args.all)
        print(f"{rel}: {text}")
        ok &= same
    for man in sorted(p.relative_to(args.a) for p in args.a.rglob("manifest.json")):
        if (args.b / man).is_file():
            same, text = compare_json(args.a / man, args.b / man)
        else:
            same, text = False, "DIFFERENT: missing in B"
        print(f"{man}: {text}")
        ok &= same
    print("RESULT: equal" if ok else "RESULT: DIFFERENT")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
