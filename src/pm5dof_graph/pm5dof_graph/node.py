"""The base node of the graph and its parameters: declared with descriptors, validated one way.

One validation path: each parameter is declared with an rclpy ``ParameterDescriptor`` (type, range, read-only),
which rclpy enforces at declaration (a params file's value) and on every runtime set; the one check rclpy has no
descriptor for, a value among allowed names (``choices``), is ours (``ParamSpec.check_choice``), registered as the
node's on-set callback. A subclass that acts on a runtime change applies it in a post-set callback
(``on_parameters_set``), as rclpy separates validating from applying.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.parameter import Parameter

from .topics import DEFAULT_NAMESPACE


class ParameterError(ValueError):
    """A node parameter has a wrong value; the message names it and what is allowed."""


class ParamSpec:
    """One declared node parameter: default, description, what values it allows, read-only or not."""

    def __init__(self, name, default, description, choices=None, minimum=None, maximum=None, read_only=True):
        self.name, self.default, self.description = name, default, description
        self.choices, self.minimum, self.maximum, self.read_only = choices, minimum, maximum, read_only

    def descriptor(self):
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         additional_constraints=self.allowed(), read_only=self.read_only)
        if isinstance(self.default, bool) or (self.minimum is None and self.maximum is None):
            return descriptor
        if isinstance(self.default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.minimum if self.minimum is not None else -2**62),
                to_value=int(self.maximum if self.maximum is not None else 2**62), step=0)]
        elif isinstance(self.default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.minimum if self.minimum is not None else -1e300),
                to_value=float(self.maximum if self.maximum is not None else 1e300), step=0.0)]
        return descriptor

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        if self.minimum is not None and self.maximum is not None:
            return f"from {self.minimum} to {self.maximum}"
        if self.minimum is not None:
            return f">= {self.minimum}"
        if self.maximum is not None:
            return f"<= {self.maximum}"
        return ""

    def check_choice(self, value) -> str | None:
        """None if ``value`` is one of the allowed names (or there are none), else the reason."""
        if self.choices and value not in self.choices:
            return f"parameter '{self.name}' = {value!r} is not {self.allowed()}"
        return None


# Parameters that several nodes share, declared once here.
START_TIMEOUT = ParamSpec("start_timeout", 60.0, "seconds to wait for the graph at start", minimum=0.1, maximum=600.0)
WITH_RECORDER = ParamSpec("with_recorder", True, "wait for the recorder to subscribe before reporting ready")


def mode_spec(description: str) -> ParamSpec:
    return ParamSpec("mode", "lockstep", description, choices=("lockstep", "realtime"))


class GraphNode(Node):
    """A node of the graph: in the namespace ``/pm5dof`` unless remapped (``-r __ns:=/cell2``), without rosout and
    the type-description service (cheaper; the parameter services stay), its parameters declared from ``specs``.

    ``self.params`` holds the values at start; ``done`` and ``exit_code`` are what ``spin.run_nodes`` watches.
    ``specs`` may be a function of the node, for defaults that depend on another parameter. A subclass that acts on
    a runtime change overrides ``on_parameters_set`` (called after the change was validated and made).
    """

    def __init__(self, name: str, specs):
        super().__init__(name, namespace=DEFAULT_NAMESPACE, enable_rosout=False,
                         parameter_overrides=[Parameter("start_type_description_service", value=False)])
        self.specs = tuple(specs(self) if callable(specs) else specs)
        self.params = declare_parameters(self, self.specs)
        self.add_on_set_parameters_callback(self.validate_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.done = False
        self.exit_code = 0

    def validate_parameters(self, parameters):
        return check_choices(self.specs, parameters)

    def on_parameters_set(self, parameters) -> None:
        """Act on parameters already validated and set (rclpy's post-set callback); nothing by default."""


def declare_parameters(node: Node, specs) -> dict:
    """Declare ``specs`` on ``node`` with descriptors; return their values, or raise ParameterError.

    rclpy refuses a value of the wrong type (InvalidParameterTypeException) or outside the descriptor's range
    (InvalidParameterValueException); both are reported naming the parameter and what it allows.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    values = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ParameterError(f"{node.get_name()}: parameter '{spec.name}': {exc}; allowed: "
                                 f"{spec.allowed() or type(spec.default).__name__}") from exc
        problem = spec.check_choice(value)
        if isinstance(value, float) and value != value:
            problem = f"parameter '{spec.name}' is NaN"
        if problem:
            raise ParameterError(f"{node.get_name()}: {problem}")
        values[spec.name] = value
    return values


def check_choices(specs, parameters):
    """An on-set-parameters callback body: refuse a name that is not among the allowed ones."""
    from rcl_interfaces.msg import SetParametersResult

    by_name = {spec.name: spec for spec in specs}
    for parameter in parameters:
        spec = by_name.get(parameter.name)
        problem = spec.check_choice(parameter.value) if spec is not None else None
        if problem:
            return SetParametersResult(successful=False, reason=problem)
    return SetParametersResult(successful=True)
