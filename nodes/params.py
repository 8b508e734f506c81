"""Declare :class:`gaitstab_ros.params.ParamSpec` lists on an rclpy node, strictly.

Each parameter gets its type, description and range in a ``ParameterDescriptor`` (visible to
``ros2 param describe``), its value is validated by the same code the offline tools use, and any
parameter given to the node (params file, ``-p``) that no spec declares is an error.

Every parameter is declared with its spec's type, whatever the value: rclpy infers a type from a value and
takes an empty list for a byte array (ros2/rclpy#912), and rcl's YAML parser turns ``[]`` in a params file
(or ``-p name:=[]``) into an override of no type at all. Here such an override is an empty list, validated
by the spec like any other value (an empty ``double_array`` is fine, ``[]`` for a string is not), and an
empty array is declared by type and then set, so ``ros2 param get`` shows an empty array of the spec's type.

Params files are checked before rclpy parses them: importing this module in a process started with
``--ros-args --params-file FILE`` (every node module imports it before ``rclpy.init``) checks each such
file (:func:`check_params_args`) and ends the process with one line, ``[node] cannot start: FILE:LINE:...``,
and exit code 2 where rcl would raise an ``RCLError`` traceback. :func:`declare_parameters` then checks that
each file has a section for the node (rclpy would silently ignore it), with a did-you-mean.
"""

from __future__ import annotations

import os
import re
import sys
from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from gaitstab_ros.params import (BUILTIN_PARAMETERS, ParameterError, ParamSpec, check_params_file,
                                 check_params_sections, validate_all)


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


def given_parameter_names(node: Node) -> set[str]:
    """Names of parameters passed to this node from outside (params files, -p), builtins excluded."""
    overrides = getattr(node, "_parameter_overrides", {})  # rclpy keeps them here (Jazzy)
    return {n for n in overrides if n not in BUILTIN_PARAMETERS and not n.startswith("qos_overrides.")}


def given_parameter_values(node: Node) -> dict[str, Any]:
    """Values passed to this node from outside (params files, -p), builtins excluded.

    An override without a type (rcl's YAML parser gives one for ``[]``, and only for that) is an empty list.
    """
    overrides = getattr(node, "_parameter_overrides", {})
    return {n: ([] if overrides[n].type_ == Parameter.Type.NOT_SET else overrides[n].value)
            for n in given_parameter_names(node)}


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
    files, in_ros, i = [], False, 0
    while i < len(argv):
        arg = argv[i]
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--" and in_ros:
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
            i += 1
        i += 1
    return files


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


def check_params_files_apply(node: Node, argv: Sequence[str] | None = None) -> None:
    """Every ``--params-file`` given to the process has a section for ``node`` (ParameterError otherwise)."""
    fqn = node.get_fully_qualified_name()
    for path in ros_args_params_files(sys.argv if argv is None else argv):
        check_params_sections(path, fqn)


def declare_parameters(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return their validated values.

    Raises ParameterError for an unknown, mistyped or out-of-range parameter, or for a params file given to
    the process that has no section for this node; the node should let it end start-up with that message.
    """
    check_params_files_apply(node)
    values = validate_all(specs, given_parameter_values(node),
                          source=f"parameters of node '{node.get_fully_qualified_name()}'")
    for spec in specs:
        # the validated value already holds the override, coerced (YAML int 1 for a double): rclpy's raw
        # override is not applied
        _declare(node, spec, values[spec.name])
    by_name = {s.name: s for s in specs}

    def on_set(params) -> SetParametersResult:
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            try:
                spec.validate(p.value)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


# Node modules import this module before rclpy.init parses their arguments: check the params files first.
if "--ros-args" in sys.argv:
    exit_on_bad_params_args()
