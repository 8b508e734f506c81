"""Declare :class:`gaitstab_ros.params.ParamSpec` lists and typed configs on an rclpy node, strictly.

Each parameter gets its type, description and range in a ``ParameterDescriptor`` (visible to
``ros2 param describe``), its value is validated by the same code the offline tools use, and any
parameter given to the node (params file, ``-p``) that no spec declares is an error. :func:`declare_config`
declares a typed config's specs (``gaitstab_ros.params.config_class``) and returns the config, validated by its
specs and the rules between parameters (its checks), as the offline tools build it.

Read-only unless the spec says otherwise: a parameter whose spec has ``read_only=False`` (the stability
predictor's alarm threshold and hysteresis) may be set while the node runs (``ros2 param set``, the
``SetParameters`` services). The new values are validated by their specs and by the config's checks over the
whole new set (a set that breaks ``off_threshold <= on_threshold`` is refused with the reason), then the node's
``on_change(old, new)`` gets the new config — all the parameters of one request together, never half of them —
and the change is logged at INFO with old -> new values. Every other parameter is declared read-only (rclpy refuses
to set it).

Every parameter is declared with its spec's type, whatever the value: rclpy infers a type from a value and
takes an empty list for a byte array (ros2/rclpy#912), and rcl's YAML parser turns ``[]`` in a params file
(or ``-p name:=[]``) into an override of no type at all. Here such a value is an empty list, validated
by the spec like any other value (an empty ``double_array`` is fine, ``[]`` for a string is not), and an
empty array is declared by type and then set, so ``ros2 param get`` shows an empty array of the spec's type.

Where the given values come from, without rclpy's private state: they are read from the ROS arguments
themselves with the project's params-file reader (:func:`gaitstab_ros.params.ros_args_parameters`: every
``--params-file`` and ``-p`` of the process's ``--ros-args``, ``sys.argv``, which is what ``run_node`` passes to
``rclpy.init``; then those of the node's own ``cli_args`` when a caller built it with some and passes them too),
resolved as rcl and rclpy resolve them: sections for the node's fully qualified name, ``/**`` and ``*``
patterns, ``-p [node:]name:=value`` rules, the later winning in rcl's order. The other public way,
``Node(automatically_declare_parameters_from_overrides=True)`` and ``list_parameters``/``get_parameter``,
cannot be used: rclpy (Jazzy) declares each override with the type of its value, and an override of ``[]`` has
none, so ``Node()`` itself raises ``ValueError`` (config/leg_tracker_room.yaml sets ``ignore_circles: []``).

Params files are checked before rclpy parses them: importing this module in a process started with
``--ros-args --params-file FILE`` (every node module imports it before ``rclpy.init``) checks each such
file (:func:`check_params_args`) and ends the process with one line, ``[node] cannot start: FILE:LINE:...``,
and exit code 2 where rcl would raise an ``RCLError`` traceback. :func:`declare_parameters` then checks that
each file has a section for the node (rclpy would silently ignore it), with a did-you-mean.
"""

from __future__ import annotations

import array
import os
import re
import sys
from typing import Any, Callable, Sequence, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from gaitstab_ros.params import (BUILTIN_PARAMETERS, Config, ParameterError, ParamSpec, check_params_file,
                                 check_params_sections, ros_args_parameters, ros_args_rules, validate_all)

C = TypeVar("C", bound=Config)


# ParamSpec.kind -> the rclpy type it is declared with
_TYPES = {
    "bool": Parameter.Type.BOOL, "integer": Parameter.Type.INTEGER, "double": Parameter.Type.DOUBLE,
    "string": Parameter.Type.STRING, "bool_array": Parameter.Type.BOOL_ARRAY,
    "integer_array": Parameter.Type.INTEGER_ARRAY, "double_array": Parameter.Type.DOUBLE_ARRAY,
    "string_array": Parameter.Type.STRING_ARRAY,
}


def _type(spec: ParamSpec) -> Parameter.Type:
    try:
        return _TYPES[spec.kind]
    except KeyError:  # a spec whose default is [] has no element type: a programming error
        raise ParameterError(f"parameter '{spec.name}': cannot declare a parameter of kind {spec.kind} "
                             f"(give the spec a default that shows its type)") from None


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    if spec.choices:
        text += f" (one of {', '.join(spec.choices)})"
    d = ParameterDescriptor(description=text, read_only=spec.read_only, type=_type(spec).value)
    # rclpy enforces ranges only on scalars; arrays are checked by ParamSpec.validate.
    if spec.kind == "double" and (spec.minimum is not None or spec.maximum is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum if spec.minimum is not None else -1e308),
            to_value=float(spec.maximum if spec.maximum is not None else 1e308), step=0.0)]
    if spec.kind == "integer" and (spec.minimum is not None or spec.maximum is not None):
        d.integer_range = [IntegerRange(
            from_value=int(spec.minimum if spec.minimum is not None else -(2**62)),
            to_value=int(spec.maximum if spec.maximum is not None else 2**62), step=1)]
    return d


def _argv(argv: Sequence[str] | None) -> Sequence[str]:
    return sys.argv if argv is None else argv


def given_parameter_values(node: Node, argv: Sequence[str] | None = None,
                           cli_args: Sequence[str] = ()) -> dict[str, Any]:
    """Values passed to this node from outside (params files, ``-p``), builtins and ``qos_overrides.*`` excluded:
    those of the process's ROS arguments (``argv``, default ``sys.argv``), then those of the node's own
    ``cli_args`` (which rclpy applies after the global ones). ``[]`` is an empty list."""
    fqn = node.get_fully_qualified_name()
    given = ros_args_parameters(_argv(argv), fqn)
    given.update(ros_args_parameters(cli_args, fqn))
    return {n: v for n, v in given.items() if n not in BUILTIN_PARAMETERS and not n.startswith("qos_overrides.")}


def given_parameter_names(node: Node, argv: Sequence[str] | None = None, cli_args: Sequence[str] = ()) -> set[str]:
    """Names of parameters passed to this node from outside (params files, -p), builtins excluded."""
    return set(given_parameter_values(node, argv, cli_args))


def _declare(node: Node, spec: ParamSpec, value: Any) -> None:
    """Declare one parameter with its spec's type and the (validated) ``value``; overrides are already in it."""
    descriptor = _descriptor(spec)
    if spec.kind == "double_array":  # [1, 2.5] is a double_array to the spec, a mix of types to rclpy
        value = [float(v) for v in value]
    if not (isinstance(value, list) and len(value) == 0):
        node.declare_parameter(spec.name, value, descriptor, ignore_override=True)
        return
    # an empty array: rclpy would infer BYTE_ARRAY from []; declare by type (no value yet, writable), set the
    # typed empty value, then apply the real descriptor (read-only where the spec says so)
    ptype = _type(spec)
    writable = _descriptor(spec)
    writable.read_only = False
    node.declare_parameter(spec.name, ptype, writable, ignore_override=True)
    result = node.set_parameters([Parameter(spec.name, ptype, [])])[0]
    if not result.successful:
        raise ParameterError(f"parameter '{spec.name}': cannot set an empty {spec.kind}: {result.reason}")
    node.set_descriptor(spec.name, descriptor)


def ros_args_params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file FILE`` arguments inside the ``--ros-args`` blocks of ``argv`` (rcl's syntax: a block
    runs from ``--ros-args`` to ``--`` or the end)."""
    return [arg for kind, arg in ros_args_rules(argv) if kind == "file"]


def _rcl_message(exc: Exception) -> str:
    """rcl's argument error as one line: ``FILE: PROBLEM`` for a params file, without the C source places."""
    text = " ".join(str(exc).split())
    text = re.sub(r", at /\S+:\d+", "", text).removeprefix("failed to initialize rcl: ")
    m = re.match(r"Couldn't parse params file: '--params-file (.+?)'\. Error: (.*)", text)
    if m:
        return f"{m.group(1)}: rcl cannot parse the params file: {m.group(2).replace('line_num', 'line')}"
    return f"invalid ROS arguments: {text}"


def _rcl_parse(argv: Sequence[str]) -> str | None:
    """Let rcl parse ``argv`` in a context of its own (no node, no signal handlers): its error as one line,
    None if it parses. rcl's own ERROR log line about it is kept off stderr."""
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    import rclpy

    ctx = Context()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                rclpy.init(args=list(argv), context=ctx, signal_handler_options=SignalHandlerOptions.NO)
            except Exception as exc:  # RCLError and the like: what rclpy.init would raise later
                return _rcl_message(exc)
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    return None


def check_params_args(argv: Sequence[str], *, rcl: bool = True) -> str | None:
    """The first problem, as one line, with the params files named by ``--ros-args --params-file`` in
    ``argv``: unreadable, invalid YAML (file, line and column), a structure or value rcl cannot parse; then,
    with ``rcl``, whatever else rcl's own parser rejects in the arguments. None when all is well."""
    if "--ros-args" not in argv:
        return None
    for path in ros_args_params_files(argv):
        try:
            check_params_file(path)
        except ParameterError as exc:
            return str(exc)
    return _rcl_parse(argv) if rcl else None


def process_node_name(argv: Sequence[str] | None = None) -> str:
    """The node name a process was started as: its ``-r __node:=NAME`` remap, else its main module's name."""
    argv = sys.argv if argv is None else argv
    for i, arg in enumerate(argv[:-1]):
        if arg in ("-r", "--remap"):
            m = re.fullmatch(r"(?:[^:]+:)?__(?:node|name):=(.+)", argv[i + 1])
            if m:
                return m.group(1)
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    name = spec.name if spec is not None else os.path.splitext(os.path.basename(argv[0] if argv else "node"))[0]
    return name.rsplit(".", 1)[-1]


def exit_on_bad_params_args(argv: Sequence[str] | None = None) -> None:
    """End the process (exit code 2, one line on stderr) if its params files would fail in ``rclpy.init``."""
    argv = sys.argv if argv is None else argv
    problem = check_params_args(argv)
    if problem is not None:
        print(f"[{process_node_name(argv)}] cannot start: {problem}", file=sys.stderr, flush=True)
        raise SystemExit(2)


def check_params_files_apply(node: Node, argv: Sequence[str] | None = None, cli_args: Sequence[str] = ()) -> None:
    """Every ``--params-file`` given to the process (and in the node's ``cli_args``) has a section for ``node``
    (ParameterError otherwise)."""
    fqn = node.get_fully_qualified_name()
    for path in [*ros_args_params_files(_argv(argv)), *ros_args_params_files(cli_args)]:
        check_params_sections(path, fqn)


def _plain(value: Any) -> Any:
    """A parameter value from rclpy as the specs take it (rclpy gives numeric arrays as ``array.array``)."""
    return list(value) if isinstance(value, (array.array, tuple)) else value


def _declared_values(node: Node, specs: Sequence[ParamSpec], argv, cli_args) -> dict[str, Any]:
    check_params_files_apply(node, argv, cli_args)
    return validate_all(specs, given_parameter_values(node, argv, cli_args),
                        source=f"parameters of node '{node.get_fully_qualified_name()}'")


def _declare_all(node: Node, specs: Sequence[ParamSpec], values: dict[str, Any]) -> None:
    for spec in specs:
        # the validated value already holds the override, coerced (YAML int 1 for a double): rclpy's raw
        # override is not applied
        _declare(node, spec, values[spec.name])


def _format(value: Any) -> str:
    return repr(list(value)) if isinstance(value, tuple) else repr(value)


class _RunTime:
    """The set-parameter callbacks of one node: validate a request (``on_set``: each value by its spec, then
    ``make`` over the whole new set, which raises ParameterError for a broken rule), then, once rclpy has
    stored it, take it (``after_set``: the new state, logged, handed to ``on_change``)."""

    def __init__(self, node: Node, specs: Sequence[ParamSpec], state: Any, make: Callable[[Any, dict], Any],
                 describe: Callable[[Any, Any], dict], on_change: Callable[[Any, Any], None] | None):
        self.node, self.by_name, self.state = node, {s.name: s for s in specs}, state
        self.make, self.describe, self.on_change = make, describe, on_change

    def _changes(self, params) -> dict[str, Any]:
        return {p.name: _plain(p.value) for p in params if p.name in self.by_name}

    def on_set(self, params) -> SetParametersResult:
        changes = self._changes(params)
        try:
            for name, value in changes.items():
                changes[name] = self.by_name[name].validate(value)
            if changes:
                self.make(self.state, changes)  # the rules between parameters, over the whole new set
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def after_set(self, params) -> None:
        changes = self._changes(params)
        if not changes:
            return
        old = self.state
        self.state = self.make(old, changes)  # validated by on_set: cannot fail
        diff = self.describe(old, self.state)
        if diff:
            self.node.get_logger().info("parameters set at run time: " + ", ".join(
                f"{n} {_format(a)} -> {_format(b)}" for n, (a, b) in diff.items()))
        if self.on_change is not None:
            self.on_change(old, self.state)

    def register(self) -> None:
        self.node.add_on_set_parameters_callback(self.on_set)
        self.node.add_post_set_parameters_callback(self.after_set)


def declare_parameters(node: Node, specs: Sequence[ParamSpec], *, argv: Sequence[str] | None = None,
                       cli_args: Sequence[str] = (),
                       on_change: Callable[[dict[str, Any], dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return their validated values by name.

    Raises ParameterError for an unknown, mistyped or out-of-range parameter, or for a params file given to
    the process that has no section for this node; the node should let it end start-up with that message.
    ``argv``: the process's arguments (default ``sys.argv``); ``cli_args``: the node's own, if it was built with
    some. Parameters whose spec is not read-only may be set later, each value validated by its spec;
    ``on_change(old values, new values)`` follows each accepted set.
    """
    values = _declared_values(node, specs, argv, cli_args)
    _declare_all(node, specs, values)

    def make(old: dict, changes: dict) -> dict:
        return {**old, **changes}

    def describe(old: dict, new: dict) -> dict:
        return {n: (old[n], new[n]) for n in new if old[n] != new[n]}

    _RunTime(node, specs, dict(values), make, describe, on_change).register()
    return values


def declare_config(node: Node, config: type[C], *, argv: Sequence[str] | None = None, cli_args: Sequence[str] = (),
                   on_change: Callable[[C, C], None] | None = None) -> C:
    """Declare the specs of a typed config (``config.SPECS``) on ``node`` and return the config, validated by the
    specs and the config's checks (as :meth:`~gaitstab_ros.params.Config.from_values` does offline).

    Raises ParameterError as :func:`declare_parameters` does, and for values that break a rule between
    parameters (before anything is declared). Parameters whose spec is not read-only may be set while the node
    runs: a request is refused (with the reason) unless the config with all of its new values passes the specs
    and the checks; an accepted one is logged at INFO (old -> new) and ``on_change(old config, new config)`` is
    called with all of it at once.
    """
    values = _declared_values(node, config.SPECS, argv, cli_args)
    cfg = config.from_values(values)  # the rules between parameters, before anything is declared
    _declare_all(node, config.SPECS, cfg.as_dict())

    def make(old: C, changes: dict) -> C:
        return old.replace(**changes)

    def describe(old: C, new: C) -> dict:
        return old.changes(new)

    _RunTime(node, config.SPECS, cfg, make, describe, on_change).register()
    return cfg


# Node modules import this module before rclpy.init parses their arguments: check the params files first.
if "--ros-args" in sys.argv:
    exit_on_bad_params_args()
