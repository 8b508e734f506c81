"""Declare :class:`gaitstab_ros.params.ParamSpec` lists on an rclpy node, strictly.

Each parameter gets its type, description and range in a ``ParameterDescriptor`` (visible to
``ros2 param describe``), its value is validated by the same code the offline tools use, and any
parameter given to the node (params file, ``-p``) that no spec declares is an error.

Every parameter is declared with its spec's type, whatever the value: rclpy infers a type from a value and
takes an empty list for a byte array (ros2/rclpy#912), and rcl's YAML parser turns ``[]`` in a params file
(or ``-p name:=[]``) into an override of no type at all. Here such an override is an empty list, validated
by the spec like any other value (an empty ``double_array`` is fine, ``[]`` for a string is not), and an
empty array is declared by type and then set, so ``ros2 param get`` shows an empty array of the spec's type.
"""

from __future__ import annotations

from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from gaitstab_ros.params import BUILTIN_PARAMETERS, ParameterError, ParamSpec, validate_all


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


def declare_parameters(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return their validated values.

    Raises ParameterError for an unknown, mistyped or out-of-range parameter; the node should let it
    end start-up with that message.
    """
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
