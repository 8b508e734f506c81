#!/usr/bin/env python3
"""Install the ament layout of ``gaitstab_nodes`` into a prefix: what ``ros2 run gaitstab_nodes <node>`` and
launch_ros look up (resource-index marker, ``share/gaitstab_nodes/package.xml``, ``lib/gaitstab_nodes/<node>``).

The files and where they go are ``[tool.setuptools.data-files]`` in pyproject.toml, the one list. A wheel
install (``pip install .``) puts them under the prefix itself; an editable install (``pip install -e .``, what
``make setup`` does) does not (setuptools leaves data files out of editable wheels), so ``make setup`` runs this.
Copies, with the source's mode; files already up to date are left alone, so a second run changes nothing.

    .venv/bin/python scripts/install_ros_surface.py                # into this interpreter's prefix (the venv)
    .venv/bin/python scripts/install_ros_surface.py --prefix DIR
    .venv/bin/python scripts/install_ros_surface.py --check        # exit 1 if anything is missing or stale
"""

from __future__ import annotations

import argparse
import shutil
import stat
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def surface_files(root: Path = ROOT) -> list[tuple[Path, Path]]:
    """(source in the checkout, destination relative to the prefix) for every data file in pyproject.toml."""
    config = tomllib.loads((root / "pyproject.toml").read_text())
    data_files = config["tool"]["setuptools"]["data-files"]
    return [(root / src, Path(target) / Path(src).name) for target, sources in data_files.items() for src in sources]


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _up_to_date(src: Path, dst: Path) -> bool:
    return dst.is_file() and not dst.is_symlink() and dst.read_bytes() == src.read_bytes() \
        and _mode(dst) == _mode(src)


def install(prefix: Path, root: Path = ROOT, check: bool = False) -> list[str]:
    """Copy what is missing or stale (``check``: only report it); returns the destinations concerned."""
    concerned = []
    for src, rel in surface_files(root):
        if not src.is_file():
            raise FileNotFoundError(f"pyproject.toml data-files names {src.relative_to(root)}, which does not exist")
        dst = prefix / rel
        if _up_to_date(src, dst):
            continue
        concerned.append(str(rel))
        if not check:
            dst.parent.mkdir(parents=True, exist_ok=True)
            if dst.is_symlink():
                dst.unlink()
            shutil.copyfile(src, dst)
            dst.chmod(_mode(src))
    return concerned


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--prefix", type=Path, default=Path(sys.prefix),
                    help="install prefix (default: this interpreter's, %(default)s)")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a file is missing or stale")
    args = ap.parse_args(argv)
    prefix = args.prefix.resolve()
    try:
        concerned = install(prefix, check=args.check)
    except (OSError, KeyError) as exc:
        print(f"install_ros_surface: {exc}", file=sys.stderr)
        return 1
    if args.check:
        for rel in concerned:
            print(f"missing or stale: {prefix / rel}", file=sys.stderr)
        return 1 if concerned else 0
    print(f"gaitstab_nodes ament layout in {prefix}: {len(concerned)} file(s) installed, "
          f"{len(surface_files()) - len(concerned)} up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
