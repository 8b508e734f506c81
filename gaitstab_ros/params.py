"""Typed, documented, validated node parameters, independent of rclpy.

A node's parameters are a list of :class:`ParamSpec`. The rclpy side (``gaitstab_nodes.params``) declares
them with descriptors and ranges; offline tools (evaluation, dataset building) load the same YAML files
through :func:`load_params_file` with the same validation, so a node and its offline twin cannot disagree.
A key in a parameters file that no spec declares is an error, never silently ignored.

One config pattern: a spec list is the single source of a node's parameter names, types, units, ranges and
defaults, and :func:`config_class` generates its typed view from it, a frozen dataclass (``LegTrackerConfig``,
``ComEstimatorConfig``, ``StabilityConfig``, ``MonitorConfig``) with ``from_values``, ``from_file``,
``defaults``, ``replace``, ``as_dict``. Rules between parameters (``depth_min < depth_max``, ``off_threshold <=
on_threshold``, ...) are :class:`Check`\\ s attached to the spec set; the generated config runs the specs and the
checks whenever one is made, so the nodes (``gaitstab_nodes.params.declare_config``, at start-up and for every
run-time change), ``gaitstab doctor`` and the offline tools validate the same way, in one place.
:func:`ros_args_parameters` reads the values a node is given on its command line (``--params-file``, ``-p``) as
rcl resolves them, so the nodes need no private rclpy state.

Params files are read here for everyone (node start-up, ``gaitstab launch``, ``gaitstab doctor``, offline
tools) with the checks rcl would otherwise make late or with a traceback: YAML errors are one line naming
the file, line and column (:func:`read_yaml`); the file's structure and values are checked as rcl's parser
needs them (:func:`check_params_file`: no list mixing integers and floats, no nested lists, only
``ros__parameters`` in a node's section); and a file with no section for the node that reads it is an error
naming the sections found and the node (:func:`check_params_sections`, with a did-you-mean).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, ClassVar, Mapping, Self, Sequence

import yaml

# Parameters rclpy itself understands; allowed in files without a spec.
BUILTIN_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


class ParameterError(ValueError):
    """A parameter is unknown, of the wrong type or out of range. The message names it."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default (its type is the parameter's type), description, limits.

    ``minimum``/``maximum`` are inclusive bounds for numbers (applied to every element of a list);
    ``choices`` restricts strings; ``length`` fixes the length of a list.
    """

    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = True
    unit: str = ""

    @property
    def kind(self) -> str:
        return value_kind(self.default)

    def validate(self, value: Any) -> Any:
        """Return ``value`` coerced to this parameter's type, or raise ParameterError."""
        kind = self.kind
        got = value_kind(value)
        # an integer is acceptable where a float is declared (YAML writes 1 for 1.0)
        if kind == "double" and got == "integer":
            value, got = float(value), "double"
        if kind == "double_array" and got == "integer_array":
            value, got = [float(v) for v in value], "double_array"
        if kind == "double_array" and got == "empty_array":
            value, got = [], "double_array"
        if got != kind:
            raise ParameterError(f"parameter '{self.name}' must be {kind}, got {got} ({value!r})")
        values = value if isinstance(value, list) else [value]
        if kind in ("double", "double_array"):
            for v in values:
                if not math.isfinite(v):
                    raise ParameterError(f"parameter '{self.name}' must be finite, got {v!r}")
        if self.minimum is not None or self.maximum is not None:
            for v in values:
                if self.minimum is not None and v < self.minimum:
                    raise ParameterError(f"parameter '{self.name}' = {v!r} is below its minimum {self.minimum}")
                if self.maximum is not None and v > self.maximum:
                    raise ParameterError(f"parameter '{self.name}' = {v!r} is above its maximum {self.maximum}")
        if self.choices is not None and value not in self.choices:
            raise ParameterError(f"parameter '{self.name}' = {value!r} is not one of {list(self.choices)}")
        if self.length is not None and isinstance(value, list) and len(value) != self.length:
            raise ParameterError(f"parameter '{self.name}' must have {self.length} elements, got {len(value)}")
        return value


def value_kind(value: Any) -> str:
    """The ROS parameter type name of a Python value."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if isinstance(value, (list, tuple)):
        if len(value) == 0:
            return "empty_array"
        kinds = {value_kind(v) for v in value}
        if kinds == {"integer", "double"}:
            return "double_array"
        if len(kinds) == 1:
            k = kinds.pop()
            if k in ("bool", "integer", "double", "string"):
                return f"{k}_array"
        return "mixed_array"
    return type(value).__name__


def validate_all(specs: Sequence[ParamSpec], values: dict[str, Any], *, source: str = "") -> dict[str, Any]:
    """Defaults overlaid with ``values``, each validated; unknown names are an error."""
    by_name = {s.name: s for s in specs}
    where = f" in {source}" if source else ""
    unknown = sorted(set(values) - set(by_name) - BUILTIN_PARAMETERS)
    if unknown:
        hint = "; ".join(_suggest(u, by_name) for u in unknown)
        raise ParameterError(f"unknown parameter(s){where}: {hint}")
    out = {s.name: s.default for s in specs}
    for name, value in values.items():
        if name in by_name:
            try:
                out[name] = by_name[name].validate(value)
            except ParameterError as exc:
                raise ParameterError(f"{exc}{where}") from None
    return out


def _suggest(name: str, by_name: dict[str, ParamSpec]) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(by_name), n=1)
    return f"'{name}'" + (f" (did you mean '{close[0]}'?)" if close else "")


def _flatten(tree: dict, prefix: str = "") -> dict[str, Any]:
    """ROS parameter files nest dotted names: {a: {b: 1}} is parameter 'a.b'."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


# -- reading YAML files: one-line errors ---------------------------------------------------------------
class YamlFileError(ValueError):
    """A YAML file cannot be read or parsed; ``str()`` is one line naming the file (and line, column)."""


class UniqueKeyLoader(yaml.SafeLoader):
    """A SafeLoader that rejects duplicate mapping keys (PyYAML silently keeps the last one)."""


def _construct_mapping(loader: UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# 1e3 and 2E-5 are floats to rcl (and YAML 1.2), strings to PyYAML's YAML 1.1 rules: read them as rcl does
UniqueKeyLoader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9]+(\.[0-9]*)?[eE][-+]?[0-9]+$"),
                                      list("-+0123456789"))


def yaml_error_line(path: Path | str, exc: yaml.YAMLError, what: str = "YAML file") -> str:
    """``FILE:LINE:COL: invalid YAML in WHAT: PROBLEM (CONTEXT at line N)``: one line, 1-based positions."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
    where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
    context, cmark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    text = " ".join(str(problem).split())
    if context:
        text += f" ({' '.join(str(context).split())}"
        if cmark is not None and mark is not None and cmark.line != mark.line:
            text += f" at line {cmark.line + 1}"
        text += ")"
    return f"{where}: invalid YAML in {what}: {text}"


def _compose(path: Path, what: str) -> tuple[Any, yaml.Node | None]:
    """(data, node tree) of a YAML file; duplicate keys are errors; raises YamlFileError (one line)."""
    try:
        with open(path, encoding="utf-8") as stream:  # a file object: marks name the file
            loader = UniqueKeyLoader(stream)
            try:
                node = loader.get_single_node()
                data = loader.construct_document(node) if node is not None else None
            finally:
                loader.dispose()
    except OSError as exc:
        raise YamlFileError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise YamlFileError(f"{path}: {what} is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
                            f"{exc.start})") from None
    except yaml.YAMLError as exc:
        raise YamlFileError(yaml_error_line(path, exc, what)) from None
    return data, node


def read_yaml(path: Path | str, what: str = "YAML file") -> Any:
    """The contents of a YAML file; raises :class:`YamlFileError` with a one-line message."""
    return _compose(Path(path), what)[0]


# -- params files: structure, rcl's value rules, sections ------------------------------------------------
def _at(path: Path, node: yaml.Node) -> str:
    return f"{path}:{node.start_mark.line + 1}"


def _node_kind(node: yaml.Node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return f"{node.tag.rsplit(':', 1)[-1]} {node.value!r}"


_SCALAR_TAGS = {"tag:yaml.org,2002:" + t: t for t in ("int", "float", "bool", "str", "null")}


def _scalar_kind(node: yaml.ScalarNode) -> str:
    return _SCALAR_TAGS.get(node.tag, "str")


def _check_value(path: Path, name: str, node: yaml.Node) -> None:
    """One parameter value as rcl's parser takes it: a scalar or a flat list of one type."""
    if isinstance(node, yaml.MappingNode):  # a.b: nested names
        for key_node, value in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise ParameterError(f"{_at(path, key_node)}: parameter names under '{name}' must be strings")
            _check_value(path, f"{name}.{key_node.value}", value)
        return
    if not isinstance(node, yaml.SequenceNode):
        return
    kinds = []
    for item in node.value:
        if not isinstance(item, yaml.ScalarNode):
            raise ParameterError(f"{_at(path, item)}: parameter '{name}': a list may hold only numbers, booleans or "
                                 f"strings, got {_node_kind(item)} (rcl cannot read nested lists or mappings)")
        kinds.append(_scalar_kind(item))
    if set(kinds) == {"int", "float"}:
        first = node.value[kinds.index("int")]
        raise ParameterError(f"{_at(path, first)}: parameter '{name}': the list mixes integers and floats "
                             f"({first.value!r}); rcl rejects it: write every number with a decimal point "
                             f"({first.value}.0)")
    if len(set(kinds)) > 1:
        raise ParameterError(f"{_at(path, node)}: parameter '{name}': the list mixes {' and '.join(sorted(set(kinds)))} "
                             "values; rcl needs one type per list")


def _sections(path: Path, node: yaml.MappingNode, data: dict, prefix: str = "") -> list[tuple[str, dict]]:
    """(node name, its ros__parameters) for each section of a params file, in file order; nested mappings
    without ``ros__parameters`` are namespaces (``ns: {node: {ros__parameters: ...}}``)."""
    out = []
    for key_node, value_node in node.value:
        key = data_key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
        if not isinstance(key, str) or not key or key_node.tag != "tag:yaml.org,2002:str":
            raise ParameterError(f"{_at(path, key_node)}: node name {key!r} must be a non-empty string")
        name = f"{prefix}/{key.strip('/')}" if prefix else key
        section = data[data_key]
        if not isinstance(value_node, yaml.MappingNode) or not value_node.value:
            raise ParameterError(f"{_at(path, value_node)}: '{name}' must map to 'ros__parameters' (a mapping), "
                                 f"got {'an empty mapping' if isinstance(value_node, yaml.MappingNode) else _node_kind(value_node)}")
        keys = [k.value for k, _ in value_node.value]
        if "ros__parameters" in keys:
            params_node = value_node.value[keys.index("ros__parameters")][1]
            if keys != ["ros__parameters"] or not isinstance(params_node, yaml.MappingNode):
                raise ParameterError(f"{_at(path, value_node)}: section '{name}' must contain only a "
                                     "'ros__parameters' mapping")
            for pk, pv in params_node.value:
                if not isinstance(pk, yaml.ScalarNode):
                    raise ParameterError(f"{_at(path, pk)}: parameter names in '{name}' must be strings")
                _check_value(path, str(pk.value), pv)
            out.append((name, section["ros__parameters"]))
        else:
            out += _sections(path, value_node, section, name)
    return out


def check_params_file(path: Path | str) -> list[tuple[str, dict]]:
    """Read and check a ROS 2 params file; ``[(section name, ros__parameters), ...]`` in file order.

    Raises :class:`ParameterError` (one line, with the file and line) where rcl would fail to parse the file
    or silently misread it."""
    path = Path(path)
    try:
        data, node = _compose(path, "params file")
    except YamlFileError as exc:
        raise ParameterError(str(exc)) from None
    if not isinstance(node, yaml.MappingNode) or not node.value:
        got = "nothing" if node is None else ("an empty mapping" if isinstance(node, yaml.MappingNode)
                                               else _node_kind(node))
        raise ParameterError(f"{path}: a params file must map node names to 'ros__parameters' (e.g. "
                             f"'/leg_tracker:' or '/**:'), got {got}")
    return _sections(path, node, data)


def params_section_matches(key: str, fqn: str) -> bool:
    """Whether a params-file top-level ``key`` applies to node ``fqn`` (rcl's rules: a missing leading '/'
    is added, ``*`` matches one name token and ``**`` any number of them)."""
    tokens = key.strip("/").split("/") if key.strip("/") else []
    pattern = ""
    for tok in tokens:
        pattern += r"(?:/[^/]+)*" if tok == "**" else r"/[^/]+" if tok == "*" else "/" + re.escape(tok)
    return re.fullmatch(pattern, fqn) is not None


def _fqn(node_name: str) -> str:
    return node_name if node_name.startswith("/") else f"/{node_name}"


def no_section_message(path: Path | str, fqn: str, names: Sequence[str], others: Sequence[str] = ()) -> str:
    """Why a params file does not apply to node ``fqn``: the sections found, a did-you-mean, the fix.
    ``others``: names of other nodes the sections may be meant for (not a misspelling then)."""
    fqn = _fqn(fqn)
    base = fqn.rsplit("/", 1)[-1]
    hints = []
    for name in names:
        if any(params_section_matches(name, _fqn(o)) for o in others):
            continue
        bare = name.strip("/").rsplit("/", 1)[-1]
        if difflib.get_close_matches(bare, [base], n=1, cutoff=0.6):
            hints.append(f"did you mean '{fqn}' for '{name}'?")
    found = ", ".join(f"'{n}'" for n in names)
    return (f"params file {path} has no section for node '{fqn}' (sections: {found}"
            + (f"; {' '.join(hints)}" if hints else "") + f"); use '{fqn}:' or '/**:'")


def check_params_sections(path: Path | str, node_name: str,
                          sections: list[tuple[str, dict]] | None = None) -> list[tuple[str, dict]]:
    """The sections of a params file that apply to ``node_name`` (fully qualified, or a bare name taken as
    ``/name``); none is a :class:`ParameterError` naming the sections found and the node."""
    sections = check_params_file(path) if sections is None else sections
    fqn = _fqn(node_name)
    matching = [(n, p) for n, p in sections if params_section_matches(n, fqn)]
    if not matching:
        raise ParameterError(no_section_message(path, fqn, [n for n, _ in sections]))
    return matching


def read_params_file(path: Path | str, node_name: str) -> dict[str, Any]:
    """Parameters for ``node_name`` (fully qualified, e.g. ``/leg_tracker``) from a ROS 2 params YAML.

    Every section that applies to the node (its own name, ``/**``, ``*`` patterns) is merged in file order,
    the later winning, as rcl does. A file with no such section is an error (rclpy would ignore it silently).
    """
    merged: dict[str, Any] = {}
    for _, params in check_params_sections(path, node_name):
        merged.update(_flatten(params))
    return merged


def load_params_file(path: Path | str, node_name: str, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Validated parameters of one node from a params file (defaults for what the file omits)."""
    return validate_all(specs, read_params_file(path, node_name), source=str(path))


# -- cross-parameter checks -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Check:
    """A rule over several parameters of one spec set: ``problem(values)`` is None when they fit together, else
    the reason (one line naming the parameters). ``values`` reads the parameters as attributes (a typed config).

    A check belongs to the spec set that names all of ``names``; a config made from a part of the set (the
    stability monitor's from the predictor's) runs the checks whose names it has."""

    names: tuple[str, ...]
    problem: Callable[[Any], str | None]

    def __call__(self, values: Any) -> str | None:
        return self.problem(values)

    def run(self, values: Any) -> None:
        """Raise :class:`ParameterError` with the reason if the rule is broken."""
        reason = self.problem(values)
        if reason is not None:
            raise ParameterError(reason)


def cross_check(*names: str) -> Callable[[Callable[[Any], str | None]], Check]:
    """Decorator: the function (``values -> reason or None``) as a :class:`Check` over ``names``."""
    def make(fn: Callable[[Any], str | None]) -> Check:
        return Check(tuple(names), fn)
    return make


def below(lo: str, hi: str, why: str) -> Check:
    """The rule ``lo < hi`` over two parameters, broken with "parameter 'lo' = .. must be below 'hi' = .. (why)"."""
    @cross_check(lo, hi)
    def ordered(v) -> str | None:
        a, b = getattr(v, lo), getattr(v, hi)
        return None if a < b else f"parameter '{lo}' = {a} must be below '{hi}' = {b} ({why})"
    return ordered


# -- typed configs generated from the specs -----------------------------------------------------------------
_PY_TYPES = {"bool": bool, "integer": int, "double": float, "string": str}


def _py_type(spec: ParamSpec) -> Any:
    kind = spec.kind
    if kind.endswith("_array") and kind.removesuffix("_array") in _PY_TYPES:
        return tuple[_PY_TYPES[kind.removesuffix("_array")], ...]
    return _PY_TYPES.get(kind, Any)


def _freeze(value: Any) -> Any:
    """A validated value as a config field holds it: lists become tuples (a config is immutable, hashable)."""
    return tuple(value) if isinstance(value, list) else value


def _thaw(value: Any) -> Any:
    """A field's value as a parameter value (what ROS and the specs take): tuples become lists."""
    return list(value) if isinstance(value, tuple) else value


class Config:
    """Base of the typed configs :func:`config_class` makes: a frozen dataclass with one field per
    :class:`ParamSpec` (its name, its type, its default), validated when it is made, whatever the way: each field
    by its spec (type, range, choices, length; an int is taken for a double, a list for a tuple), then the spec
    set's cross-parameter checks (:class:`Check`), all raising :class:`ParameterError` with the parameter's name.

    Made from parameter values (:meth:`from_values`: defaults for the missing ones, an unknown name is an error
    with a did-you-mean), a params file (:meth:`from_file`, the node's section), the defaults (:meth:`defaults`),
    another config that has the fields (:meth:`from_config`), or keyword arguments as any dataclass.
    """

    SPECS: ClassVar[tuple[ParamSpec, ...]] = ()
    CHECKS: ClassVar[tuple[Check, ...]] = ()
    NODE_NAME: ClassVar[str | None] = None

    def __post_init__(self) -> None:
        for spec in self.SPECS:
            object.__setattr__(self, spec.name, _freeze(spec.validate(_thaw(getattr(self, spec.name)))))
        for check in self.CHECKS:
            check.run(self)

    # -- construction ------------------------------------------------------------------------------------
    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(s.name for s in cls.SPECS)

    @classmethod
    def spec(cls, name: str) -> ParamSpec:
        for s in cls.SPECS:
            if s.name == name:
                return s
        raise KeyError(name)

    @classmethod
    def from_values(cls, values: Mapping[str, Any], *, source: str = "") -> Self:
        """From parameter values by name (missing ones take their defaults; ROS builtins such as use_sim_time are
        ignored); ``source`` is named in the message of a value its spec refuses."""
        v = validate_all(cls.SPECS, dict(values), source=source)
        return cls(**v)

    @classmethod
    def from_file(cls, path: Path | str, overrides: Mapping[str, Any] | None = None) -> Self:
        """From a ROS 2 params file (the sections for ``NODE_NAME``), then ``overrides`` on top."""
        if cls.NODE_NAME is None:
            raise TypeError(f"{cls.__name__} belongs to no node: it cannot read a params file")
        values = load_params_file(path, cls.NODE_NAME, cls.SPECS)
        values.update(overrides or {})
        return cls.from_values(values)

    @classmethod
    def defaults(cls) -> Self:
        """Every parameter at its spec's default."""
        return cls()

    @classmethod
    def default(cls, **overrides: Any) -> Self:
        """The defaults with ``overrides`` (validated, unknown names refused)."""
        return cls.from_values(overrides)

    @classmethod
    def from_config(cls, other: Any) -> Self:
        """This config's fields taken from ``other`` (a config or a values mapping with at least these names)."""
        get = other.__getitem__ if isinstance(other, Mapping) else (lambda n: getattr(other, n))
        return cls(**{n: get(n) for n in cls.names()})

    def replace(self, **changes: Any) -> Self:
        """A copy with some parameters changed, validated again (an unknown name is an error)."""
        return type(self).from_values({**self.as_dict(), **changes})

    # -- reading -----------------------------------------------------------------------------------------
    def as_dict(self) -> dict[str, Any]:
        """The parameter values by name, as ROS and the specs take them (arrays as lists)."""
        return {n: _thaw(getattr(self, n)) for n in self.names()}

    def changes(self, other: "Config") -> dict[str, tuple[Any, Any]]:
        """``{name: (this value, other's value)}`` for the parameters that differ."""
        return {n: (getattr(self, n), getattr(other, n)) for n in self.names() if getattr(self, n) != getattr(other, n)}

    def check(self) -> None:
        """Validate again (each field by its spec, then the checks): a config is validated when it is made, so
        this raises only for one changed behind the dataclass's back."""
        Config.__post_init__(self)


def config_class(specs: Sequence[ParamSpec] | str, *args: Any, checks: Sequence[Check] = (),
                 node: str | None = None) -> Any:
    """A typed config generated from ``specs``: the one source of names, types, units, ranges and defaults.

    As a class decorator, ``@config_class(PARAMS, checks=CHECKS, node=NODE_NAME)`` over ``class
    LegTrackerConfig(Config)`` (whose body may add derived properties) makes the class a frozen dataclass with a
    field per spec, in the specs' order; called with a name, ``config_class("Name", PARAMS, checks=...)`` returns
    a new such class. Of ``checks`` the class keeps those over its own fields (see :class:`Check`). ``node``: the
    node whose section of a params file :meth:`Config.from_file` reads.
    """
    if isinstance(specs, str):
        name, specs = specs, args[0]
        module = sys._getframe(1).f_globals.get("__name__", __name__)
        return config_class(specs, checks=checks, node=node)(type(name, (Config,), {"__module__": module,
                                                                                    "__qualname__": name}))
    specs = tuple(specs)
    names = {s.name for s in specs}
    if len(names) != len(specs):
        raise ValueError("config_class: duplicate parameter names in the specs")
    clash = sorted(n for n in names if hasattr(Config, n))
    if clash:
        raise ValueError(f"config_class: parameter name(s) {clash} are names of Config's own attributes")

    def make(cls: type) -> type:
        if not issubclass(cls, Config):
            raise TypeError(f"{cls.__name__} must derive from gaitstab_ros.params.Config")
        annotations = {}
        for s in specs:
            annotations[s.name] = _py_type(s)
            setattr(cls, s.name, _freeze(s.validate(s.default)))
        cls.__annotations__ = {**annotations, **{k: v for k, v in cls.__dict__.get("__annotations__", {}).items()
                                                 if k not in annotations}}
        cls.SPECS = specs
        cls.CHECKS = tuple(c for c in checks if set(c.names) <= names)
        cls.NODE_NAME = node
        return dataclasses.dataclass(frozen=True)(cls)

    return make


# -- the parameters a node is given on its command line, as rcl resolves them --------------------------------
_ROS_FLAGS_WITH_VALUE = frozenset({"-r", "--remap", "-p", "--param", "--params-file", "-e", "--enclave",
                                   "--log-level", "--log-config-file", "--log-file-name"})


def ros_args_rules(argv: Sequence[str]) -> list[tuple[str, str]]:
    """The parameter rules inside the ``--ros-args`` blocks of ``argv``, in order: ``("file", PATH)`` for
    ``--params-file PATH`` and ``("param", RULE)`` for ``-p``/``--param RULE`` (rcl's syntax: a block runs from
    ``--ros-args`` to ``--`` or the end; flags that take a value skip it)."""
    rules, in_ros, i = [], False, 0
    while i < len(argv):
        arg = argv[i]
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--" and in_ros:
            in_ros = False
        elif in_ros and arg in _ROS_FLAGS_WITH_VALUE and i + 1 < len(argv):
            if arg == "--params-file":
                rules.append(("file", argv[i + 1]))
            elif arg in ("-p", "--param"):
                rules.append(("param", argv[i + 1]))
            i += 1
        i += 1
    return rules


def parse_param_rule(rule: str) -> tuple[str, str, Any]:
    """``[NODE:]NAME:=VALUE`` (a ``-p`` rule) as (node key, name, value): the key is ``/**`` without a node
    name, as rcl files it; the value is read as YAML, as in a params file."""
    left, sep, text = rule.partition(":=")
    if not sep or not left:
        raise ParameterError(f"parameter rule {rule!r} is not NAME:=VALUE")
    node, _, name = left.rpartition(":")
    try:
        value = yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as exc:
        raise ParameterError(f"parameter rule {rule!r}: invalid YAML value: {' '.join(str(exc).split())}") from None
    return (node or "/**"), name, value


def ros_args_parameters(argv: Sequence[str], node_name: str) -> dict[str, Any]:
    """The parameter values the ``--ros-args`` of ``argv`` give node ``node_name`` (fully qualified, or a bare
    name taken as ``/name``), resolved as rcl and rclpy resolve them (checked against them, Jazzy):

    every params file section and every ``-p`` rule (``-p NAME:=V`` is filed under ``/**``, ``-p NODE:NAME:=V``
    under ``NODE``) adds to one entry per node key, the keys in the order they first appear over all the
    arguments and a later value for the same key and name replacing the earlier one; the entries whose key
    matches the node (its name, ``/**``, ``*`` patterns) are then merged in that order, the later winning.
    Params files must pass :func:`check_params_file` (a :class:`ParameterError` otherwise)."""
    fqn = _fqn(node_name)
    entries: dict[str, dict[str, Any]] = {}
    for kind, arg in ros_args_rules(argv):
        if kind == "file":
            for section, params in check_params_file(arg):
                entries.setdefault(section, {}).update(_flatten(params))
        else:
            key, name, value = parse_param_rule(arg)
            entries.setdefault(key, {})[name] = value
    out: dict[str, Any] = {}
    for key, params in entries.items():
        if params_section_matches(key, fqn):
            out.update(params)
    return out
