"""Install checks that need no ROS runtime: config files, model checksums, message sources.

Each check returns a :class:`CheckResult`; ``gaitstab doctor`` prints one line per result.
"""

from __future__ import annotations

import hashlib
import importlib
from dataclasses import dataclass
from pathlib import Path

import yaml

from gaitstab_ros import paths
from gaitstab_ros.params import ParameterError, load_params_file, read_params_file

# Node name in params files -> "module:ATTRIBUTE" holding its list of ParamSpec. Each node issue adds
# its entry, so the doctor validates every shipped params file against the specs the node declares.
NODE_PARAM_SPECS: dict[str, str] = {
    "stability_predictor": "gaitstab_ros.stability.config:PARAMS",
    "leg_tracker": "gaitstab_ros.legs.config:PARAMS",
    "com_estimator": "gaitstab_ros.com.config:PARAMS",
    "pose_detector": "gaitstab_ros.com.config:DETECTOR_PARAMS",
}
# Node name -> "module:CLASS" of the typed config generated from those specs (gaitstab_ros.params.config_class): it
# validates a node's values the way the node does at start-up, each by its spec and then the rules between them.
NODE_CONFIGS: dict[str, str] = {
    "stability_predictor": "gaitstab_ros.stability.config:StabilityConfig",
    "leg_tracker": "gaitstab_ros.legs.config:LegTrackerConfig",
    "com_estimator": "gaitstab_ros.com.config:ComEstimatorConfig",
    "pose_detector": "gaitstab_ros.com.config:PoseDetectorConfig",
}

CHECKSUM_FILE = "SHA256SUMS"


@dataclass(frozen=True)
class CheckResult:
    name: str
    ok: bool
    detail: str = ""
    skipped: bool = False

    def line(self) -> str:
        tag = "SKIP" if self.skipped else ("PASS" if self.ok else "FAIL")
        return f"[{tag}] {self.name}" + (f": {self.detail}" if self.detail else "")


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_models(models: Path | None = None) -> list[CheckResult]:
    """Every file listed in ``models/SHA256SUMS`` exists and matches its checksum."""
    models = paths.models_dir() if models is None else models
    sums = models / CHECKSUM_FILE
    if not sums.is_file():
        return [CheckResult("model files", True, f"no {sums.relative_to(paths.repo_root())} yet (no model shipped)",
                            skipped=True)]
    results = []
    for n, line in enumerate(sums.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 2:
            results.append(CheckResult(f"model checksums line {n}", False, f"malformed: {line!r}"))
            continue
        digest, name = parts[0], parts[1].lstrip("*")
        f = models / name
        if not f.is_file():
            results.append(CheckResult(f"model {name}", False, "missing"))
        elif sha256(f) != digest:
            results.append(CheckResult(f"model {name}", False, "checksum mismatch (corrupt or changed file)"))
        else:
            results.append(CheckResult(f"model {name}", True, "checksum ok"))
    return results or [CheckResult("model files", False, f"{sums} lists no files")]


def _specs(ref: str):
    """The object a ``"module:ATTRIBUTE"`` reference names (a spec list of NODE_PARAM_SPECS, a config class of
    NODE_CONFIGS)."""
    module, attr = ref.split(":")
    return getattr(importlib.import_module(module), attr)


def config_class_of(node: str):
    """The typed config class of a node of ``NODE_CONFIGS``."""
    return _specs(NODE_CONFIGS[node])


def check_config_file(path: Path) -> CheckResult:
    """Parse one config file by what it is: graph file, replay contract, or node parameters."""
    name = f"config {path.name}"
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        return CheckResult(name, False, f"not valid YAML: {exc}")
    if not isinstance(doc, dict):
        return CheckResult(name, False, "top level is not a mapping")
    try:
        if "graph" in doc:
            from gaitstab_ros.launch import load_graph

            graph = load_graph(path)
            return CheckResult(name, True, f"graph with {len(graph.nodes)} node(s)")
        if "replay" in doc:
            from gaitstab_ros.replay.contract import load_contract

            c = load_contract(path)
            return CheckResult(name, True, f"replay contract, {len(c.inputs)} input(s), {len(c.outputs)} output(s)")
        checked = []
        for key in doc:
            node = key.strip("/")
            read_params_file(path, node)  # structure
            if node in NODE_CONFIGS:
                cls = config_class_of(node)
                values = load_params_file(path, node, cls.SPECS)  # each value by its spec (the message names the file)
                try:
                    cls.from_values(values)  # then the rules between them, as the node checks them at start-up
                except ParameterError as exc:
                    return CheckResult(name, False, f"{path}: {exc}")
                checked.append(node)
        detail = f"parameters for {', '.join(k.strip('/') for k in doc)}"
        if checked:
            detail += f" (validated: {', '.join(checked)})"
        return CheckResult(name, True, detail)
    except (ParameterError, ValueError) as exc:
        return CheckResult(name, False, str(exc))


def check_configs(config: Path | None = None) -> list[CheckResult]:
    config = paths.config_dir() if config is None else config
    files = sorted(config.glob("*.yaml"))
    if not files:
        return [CheckResult("config files", False, f"no *.yaml in {config}")]
    return [check_config_file(f) for f in files]


def check_message_sources() -> CheckResult:
    """The installed gaitstab_msgs definitions are the checkout's (a stale build is caught here)."""
    src, inst = paths.msg_source_dir(), paths.msg_installed_dir()
    if not inst.is_dir():
        return CheckResult("gaitstab_msgs installed", False, f"{inst} missing: run `make setup`")
    if not src.is_dir():
        return CheckResult("gaitstab_msgs installed", True, "installed copy only (no checkout)")
    a = {p.name: p.read_text() for p in src.glob("*.msg")}
    b = {p.name: p.read_text() for p in inst.glob("*.msg")}
    if a != b:
        diff = sorted(set(a) ^ set(b)) + sorted(k for k in set(a) & set(b) if a[k] != b[k])
        return CheckResult("gaitstab_msgs installed", False, f"build is stale ({', '.join(diff)}): run `make setup`")
    return CheckResult("gaitstab_msgs installed", True, f"{len(a)} definitions match msg_defs/")


def check_type_hashes() -> CheckResult:
    """rosbags' RIHS01 hashes of gaitstab_msgs equal the ones rosidl generated."""
    import json

    from gaitstab_ros.bag.typestore import gaitstab_type_names, typestore

    store = typestore()
    bad = []
    names = gaitstab_type_names()
    for full in names:
        js = paths.msg_installed_dir() / f"{full.rsplit('/', 1)[1]}.json"
        if not js.is_file():
            bad.append(f"{full}: no {js.name}")
            continue
        want = json.loads(js.read_text())["type_hashes"][0]["hash_string"]
        if store.hash_rihs01(full) != want:
            bad.append(full)
    if bad:
        return CheckResult("type hashes rosbags = rosidl", False, ", ".join(bad))
    return CheckResult("type hashes rosbags = rosidl", True, f"{len(names)} types")
