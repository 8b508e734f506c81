"""``gaitstab doctor``: check the install, one pass/fail line per check; exit 0 only if all pass.

Config files are checked here before ``gaitstab_ros.checks`` validates them (:func:`check_config_files`):
a YAML error is one line with the file, line and column; a params file must be readable by rcl (no list
mixing integers and floats, ...), each of its sections must apply to a node we know (the nodes of
``gaitstab_ros.checks.NODE_PARAM_SPECS`` and of the graph files next to it; wildcards count), with a
did-you-mean for a misspelt one, and its values must pass the node's cross-parameter checks
(``depth_min < depth_max`` and the like) as well as each parameter's own range.
"""

from __future__ import annotations

import argparse
import difflib
from pathlib import Path
from typing import Any, Callable


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--skip-dds", action="store_true", help="skip the DDS loopback check")


def _cross_checks() -> dict[str, Callable[[dict[str, Any]], Any]]:
    """Node name -> the validation of its parameter values (raises ParameterError): its typed config's
    ``from_values`` (specs, then the rules between parameters), as the node runs it at start-up."""
    from gaitstab_ros import checks

    return {node: checks.config_class_of(node).from_values for node in checks.NODE_CONFIGS}


def _graph_node_names(files: list[Path]) -> set[str]:
    """Fully qualified names of the nodes of the graph files among ``files`` (the ones that load)."""
    from gaitstab_ros.launch import GraphError, load_graph
    from gaitstab_ros.params import YamlFileError, read_yaml

    names = set()
    for f in files:
        try:
            doc = read_yaml(f, "config file")
            if isinstance(doc, dict) and "graph" in doc:
                graph = load_graph(f)
                names |= {graph.fqn(n) for n in graph.nodes}
        except (YamlFileError, GraphError):
            continue  # reported by the file's own check
    return names


def check_config_file(path: Path, known: set[str]):
    """One config file: YAML, then (for a params file) rcl's rules, sections against ``known`` node names
    (fully qualified) and the nodes' cross-parameter checks, then ``gaitstab_ros.checks.check_config_file``."""
    from gaitstab_ros import checks
    from gaitstab_ros.params import (ParameterError, YamlFileError, check_params_file, load_params_file,
                                     params_section_matches, read_yaml)

    name = f"config {path.name}"
    try:
        doc = read_yaml(path, "config file")
    except YamlFileError as exc:
        return checks.CheckResult(name, False, str(exc))
    if not isinstance(doc, dict) or "graph" in doc or "replay" in doc:
        return checks.check_config_file(path)
    try:
        sections = [s for s, _ in check_params_file(path)]
    except ParameterError as exc:
        return checks.CheckResult(name, False, str(exc))
    for section in sections:
        if not any(params_section_matches(section, fqn) for fqn in known):
            close = difflib.get_close_matches(section.strip("/"), sorted(k.strip("/") for k in known), n=1)
            hint = f" (did you mean '/{close[0]}'?)" if close else ""
            return checks.CheckResult(name, False, f"section '{section}' applies to no node we know{hint}; known: "
                                                   f"{', '.join(sorted(known))}")
    result = checks.check_config_file(path)
    if not result.ok:
        return result
    cross = _cross_checks()
    for node, check in cross.items():
        if any(params_section_matches(section, f"/{node}") for section in sections):
            try:
                check(load_params_file(path, node, checks.config_class_of(node).SPECS))
            except ParameterError as exc:
                return checks.CheckResult(name, False, f"{path}: {exc}")
    return result


def check_config_files(config: Path | None = None):
    """:func:`check_config_file` for every ``*.yaml`` in the config folder."""
    from gaitstab_ros import checks, paths

    config = paths.config_dir() if config is None else config
    files = sorted(config.glob("*.yaml"))
    if not files:
        return [checks.CheckResult("config files", False, f"no *.yaml in {config}")]
    known = {f"/{n}" for n in checks.NODE_PARAM_SPECS} | _graph_node_names(files)
    return [check_config_file(f, known) for f in files]


def check_model_bundle(models: Path | None = None):
    """The shipped stability model loads as the node loads it (card, array file, normalisation; numpy only)."""
    from gaitstab_ros import checks, paths
    from gaitstab_ros.stability.artifact import ModelFileError, load_bundle
    from gaitstab_ros.stability.config import DEFAULT_MODEL

    card = (paths.models_dir() if models is None else models) / DEFAULT_MODEL
    name = f"model bundle {card.name}"
    if not card.is_file() and not (card.parent / checks.CHECKSUM_FILE).is_file():
        return checks.CheckResult(name, True, f"no {card} yet (no model shipped)", skipped=True)
    try:
        bundle = load_bundle(card)
    except ModelFileError as exc:
        return checks.CheckResult(name, False, str(exc))
    return checks.CheckResult(name, True, f"loads ({bundle.meta.get('arrays_file')}, window {bundle.window}, "
                                          f"{len(bundle.arrays)} arrays verified)")


def run(args: argparse.Namespace) -> int:
    from gaitstab_ros import checks

    results = []

    def emit(items):
        for r in items:
            print(r.line(), flush=True)
            results.append(r)

    try:
        from gaitstab_ros.rostools import doctor
    except Exception as exc:  # rclpy itself missing
        emit([checks.CheckResult("rclpy and RMW load", False, f"{type(exc).__name__}: {exc}")])
        doctor = None
    if doctor is not None:
        emit([doctor.check_rclpy(), doctor.check_message_roundtrip()])
    emit([checks.check_message_sources(), checks.check_type_hashes()])
    if doctor is not None and not args.skip_dds:
        emit([doctor.check_dds_loopback()])
    emit(check_config_files())
    emit(checks.check_models())
    emit([check_model_bundle()])
    failed = [r for r in results if not r.ok]
    print(f"doctor: {len(results) - len(failed)}/{len(results)} checks passed"
          + (f"; failed: {', '.join(r.name for r in failed)}" if failed else ""))
    return 0 if not failed else 1
