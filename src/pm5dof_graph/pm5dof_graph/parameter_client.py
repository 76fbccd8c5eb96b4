"""One client of a node's parameters and one conversion of their values, for every tool that reads or sets them:
``scripts/pm5dof-param`` (and its run's daemon), the live view's bridge (Foxglove's parameters panel) and the
scene node (the trajectory node's signal).

``ParameterClient`` is rclpy's ``AsyncParameterClient`` (the parameter services of one node: list, get, describe,
set) with the answers as plain values; each call returns a ``Future`` that the caller's executor completes, so a
node waits for it on its own terms: a command spins until it is done (``wait``), the bridge blocks its SDK thread
on it while the executor spins, the scene node polls it. Values go one way (``to_parameter_value``: a Python value
as a ParameterValue of the declared type, converted where nothing is lost, 2 for a double is 2.0) and come back one
way (``native_value``).
"""
from __future__ import annotations

from rclpy.parameter import Parameter, parameter_value_to_python

# ros2 param get's label of each parameter type, and what a value of that type is, in words
TYPES = {  # rcl_interfaces ParameterType: (label, wanted)
    1: ("Boolean value is:", "true or false"), 2: ("Integer value is:", "an integer"),
    3: ("Double value is:", "a number"), 4: ("String value is:", "a string"), 5: ("Byte values are:", "bytes"),
    6: ("Boolean values are:", "a list of true/false"), 7: ("Integer values are:", "a list of integers"),
    8: ("Double values are:", "a list of numbers [1.0, 2.0]"), 9: ("String values are:", "a list of strings [a, b]"),
}


class ValueTypeError(ValueError):
    """A value that is not of a parameter's declared type; the message says what it would need to be."""


def native_value(value):
    """An rcl_interfaces ParameterValue as a plain Python value (arrays as lists; None when not set)."""
    native = parameter_value_to_python(value)
    return native if native is None or isinstance(native, (str, bytes, bool, int, float)) else list(native)


def to_parameter_value(value, declared_type: int):
    """``value`` as an rcl_interfaces ParameterValue of the parameter's ``declared_type``, first converted where
    nothing is lost (2 for a double is 2.0, 2 for a string is '2'), or ValueTypeError saying what is needed."""
    kind = Parameter.Type(declared_type)
    if kind is Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    elif kind is Parameter.Type.STRING and isinstance(value, (int, float, bool)):
        value = str(value).lower() if isinstance(value, bool) else str(value)
    elif kind is Parameter.Type.DOUBLE_ARRAY and isinstance(value, list):
        value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    if declared_type not in TYPES:
        raise ValueTypeError(f"cannot set a parameter of type {declared_type}")
    items = value if isinstance(value, list) else [value]
    if kind in (Parameter.Type.INTEGER, Parameter.Type.INTEGER_ARRAY) and any(isinstance(v, bool) for v in items):
        raise ValueTypeError(f"expected {TYPES[declared_type][1]}, got {value!r}")
    try:
        return Parameter("value", kind, value).get_parameter_value()
    except (ValueError, TypeError):
        raise ValueTypeError(f"expected {TYPES[declared_type][1]}, got {value!r}") from None


def format_value(value) -> str:
    """``ros2 param get``'s line for a ParameterValue."""
    if value.type not in TYPES:
        return "Parameter not set."
    return f"{TYPES[value.type][0]} {parameter_value_to_python(value)}"


class ParameterClient:
    """The parameter services of the node ``target`` (its full name, ``/pm5dof/controller``), called from
    ``node``. Each call returns a Future whose result is the plain answer; the caller's executor completes it."""

    def __init__(self, node, target: str):
        from rclpy.parameter_client import AsyncParameterClient

        self.node, self.target = node, target
        self.client = AsyncParameterClient(node, target)

    def ready(self) -> bool:
        """Whether the node's parameter services are there (discovered)."""
        return self.client.services_are_ready()

    def wait_ready(self, timeout: float) -> bool:
        return self.client.wait_for_services(timeout_sec=timeout)

    def list(self, prefixes=None):
        """Future -> the node's parameter names (those under ``prefixes``, or all), sorted."""
        return _then(self.client.list_parameters(list(prefixes or [])), lambda answer: sorted(answer.result.names))

    def get(self, names):
        """Future -> {name: ParameterValue} of those of ``names`` the node declares. rclpy's service answers no
        value at all when one name is not declared: then the node's names are listed and the declared ones asked
        again."""
        from rclpy.task import Future

        names, result = list(names), Future()

        def values(asked, answer) -> dict:
            return {name: value for name, value in zip(asked, answer.values, strict=True) if value.type != 0}

        def first(answer) -> None:
            if len(answer.values) == len(names):
                result.set_result(values(names, answer))
                return
            _on(self.client.list_parameters([]), declared, result)

        def declared(listing) -> None:
            known = [name for name in names if name in set(listing.result.names)]
            if not known:
                result.set_result({})
                return
            _on(self.client.get_parameters(known), lambda answer: result.set_result(values(known, answer)), result)

        _on(self.client.get_parameters(names), first, result)
        return result

    def describe(self, name: str):
        """Future -> the declared type of ``name`` (0, not set, when the node does not declare it: rclpy's
        service answers no descriptor then)."""
        return _then(self.client.describe_parameters([name]),
                     lambda answer: answer.descriptors[0].type if answer.descriptors else 0)

    def set(self, name: str, value):
        """Future -> (successful, reason) of setting ``name`` to ``value`` (a ParameterValue:
        ``to_parameter_value``)."""
        from rcl_interfaces.msg import Parameter as ParameterMessage

        def result(answer):
            outcome = answer.results[0]
            return bool(outcome.successful), outcome.reason

        return _then(self.client.set_parameters([ParameterMessage(name=name, value=value)]), result)


def _then(future, convert):
    """A Future done with ``convert(answer)`` when ``future`` is (rclpy's futures have no ``then``)."""
    from rclpy.task import Future

    converted = Future()
    _on(future, lambda answer: converted.set_result(convert(answer)), converted)
    return converted


def _on(future, step, result) -> None:
    """``step(answer)`` when ``future`` is done; what fails, in the service or in ``step``, goes to ``result``
    (the Future the caller waits for)."""

    def done(source):
        try:
            step(source.result())
        except Exception as exc:  # noqa: BLE001 - handed to whoever waits for the answer
            result.set_exception(exc)

    future.add_done_callback(done)
