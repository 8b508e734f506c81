"""The simulator's fingerprint covers every core module the simulator imports (so stale data is found)."""

import ast
from pathlib import Path

from gaitstab_ros.sim import fingerprint as fp


def _imported_core_modules() -> set[str]:
    out = set()
    for path in fp.SIM_DIR.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else [])
            out |= {n for n in names if n.startswith("gaitstab_ros.") and not n.startswith("gaitstab_ros.sim")}
    return out


def test_every_imported_core_module_is_hashed():
    covered = {f.resolve() for f in fp.source_files()}
    for mod in _imported_core_modules():
        rel = Path(*mod.split(".")[1:])
        candidates = [fp.CORE_DIR / rel.with_suffix(".py"), fp.CORE_DIR / rel / "__init__.py"]
        path = next((c for c in candidates if c.is_file()), None)
        assert path is not None, mod
        assert path.resolve() in covered, f"{mod} ({path}) is imported by the simulator but not in its fingerprint"


def test_fingerprint_is_stable_and_hex():
    a = fp.simulator_fingerprint()
    assert a == fp.simulator_fingerprint() and len(a) == 64 and int(a, 16) >= 0
