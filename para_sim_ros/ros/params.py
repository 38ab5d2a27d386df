"""ROS 2 parameters from the shared registry: descriptors with ranges, validation, runtime checks."""

from __future__ import annotations

from array import array
from collections.abc import Callable, Iterable
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import (
    DISPERSION_KEY,
    SPECS,
    Scenario,
    Spec,
    check_value,
    checked_scenario,
    conversions,
    node_parameters,
    read_files,
)
from para_sim_ros.physics.profiles import PROFILE_KEYS
from para_sim_ros.ros.status import PARAMETER as STATUS

#: Parameters a running node cannot honour a change of: refused at runtime, not accepted and ignored.
FIXED_AT_START = {
    "per_jumper_topics": "fixed at start-up (the topics are created then); restart the node to change it",
    "wind.table_file": "a node reads a file only from its own parameter file at start-up, never for a caller "
                       "(any DDS peer can set a parameter): set wind.table rows instead",
}
_TYPES = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER, bool: Parameter.Type.BOOL,
          str: Parameter.Type.STRING, list: Parameter.Type.DOUBLE_ARRAY}


def descriptor(name: str, spec: Spec) -> ParameterDescriptor:
    """A descriptor carrying the unit, the source and the allowed range of one parameter."""
    d = ParameterDescriptor(name=name, type=_TYPES[spec.kind].value, description=f"{spec.doc} [{spec.unit}]".strip(),
                            additional_constraints=f"allowed: {spec.range_text()}", dynamic_typing=True)
    if spec.kind in (float, list) and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif spec.kind is int and spec.low is not None and spec.high is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


def declare(node: Node, names: Iterable[str] | None = None) -> dict[str, Any]:
    """Declare the named registry parameters (all by default); return their validated values.

    Types are dynamic so that `-p aircraft.speed:=60` (an integer) is accepted as 60.0;
    the registry's own check validates and normalises every value.
    """
    values, typed = {}, {}
    for name in names if names is not None else SPECS:
        spec = SPECS[name]
        # A profile's constant is unset unless given: `model` then sets it (physics/profiles.py).
        default = None if (spec.kind is list and not spec.default) or name in PROFILE_KEYS else spec.default
        try:
            value = node.declare_parameter(name, default, descriptor(name, spec)).value
        except (InvalidParameterTypeException, InvalidParameterValueException):
            raise ConfigError(name, f"value outside the allowed range {spec.range_text()}") from None
        raw = plain(value)
        values[name] = None if value is None and name in PROFILE_KEYS else check_value(name, raw)
        typed[name] = raw
    for line in conversions(typed):  # a value given with a unit (130kt), said once with its SI value
        node.get_logger().info(line)
    return values


def unknown_overrides(node: Node) -> list[str]:
    """Parameter names given to the node (params file, -p) that the registry does not know.

    A Monte Carlo config's `dispersion.*` block is not the node's: it is left alone, not refused; nor are
    rclpy's `use_sim_time` and every node's `status_file` (ros/status.py).
    """
    given = getattr(node, "_parameter_overrides", {})
    return sorted(n for n in given if n not in SPECS and n not in ("use_sim_time", STATUS)
                  and not n.startswith(f"{DISPERSION_KEY}."))


def load_own(node: Node, role: str) -> dict[str, Any]:
    """Refuse unknown parameters; declare and validate the ones this node honours (node_parameters).

    A shared `/**` file's other names (the simulator's physics for the monitor, the monitor's
    thresholds for the simulator) are known but not this node's: not declared, so a runtime
    `set` of one is refused as undeclared instead of "successful" and ignored.
    """
    unknown = unknown_overrides(node)
    if unknown:
        raise ConfigError(unknown[0], "unknown parameter (not in the para_sim_ros registry)")
    return declare(node, node_parameters(role))


def load_scenario(node: Node) -> tuple[Scenario, dict[str, Any]]:
    """The simulator's parameters, validated, and the scenario they make (its document readable by the monitor)."""
    declared = load_own(node, "simulator")
    values = read_files(declared)  # a sounding file is read here, once
    changed = [Parameter(k, value=v) for k, v in values.items() if v != declared[k]]
    if changed:  # the node's parameters say what it flies: the rows, and no path
        node.set_parameters(changed)
    return checked_scenario(values)[0], values


def plain(value: Any) -> Any:
    """A parameter value as the registry checks it: rclpy hands arrays over as array('d'), not lists."""
    return list(value) if isinstance(value, array) else value


def runtime_guard(values: dict[str, Any], on_accept: Callable[[dict[str, Any]], None],
                  check: Callable[[Scenario], None] | None = None
                  ) -> Callable[[list[Parameter]], SetParametersResult]:
    """An on-set-parameters callback: refuse, with the reason, any change that fails validation.

    check: the node's own condition on the scenario the change makes (ConfigError to refuse):
    what a later ~/reset could not apply is refused now, never accepted and then refused there.
    """
    def callback(params: list[Parameter]) -> SetParametersResult:
        merged = dict(values)
        try:
            for p in params:
                if p.name == "use_sim_time":
                    continue
                if p.name not in values:
                    return SetParametersResult(successful=False, reason=f"{p.name}: not a parameter of this node")
                if p.name in FIXED_AT_START and p.value != values[p.name]:
                    return SetParametersResult(successful=False, reason=f"{p.name}: {FIXED_AT_START[p.name]}")
                unset = p.value is None and p.name in PROFILE_KEYS  # back to the profile's value
                merged[p.name] = None if unset else check_value(p.name, plain(p.value))
            scenario = checked_scenario(merged)[0]
            if check is not None:
                check(scenario)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        values.update(merged)
        on_accept(merged)
        return SetParametersResult(successful=True)
    return callback
