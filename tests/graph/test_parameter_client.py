"""The one conversion of parameter values (pm5dof_graph.parameter_client): what pm5dof-param, the live view and the
scene node send and read back."""
from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterType

from pm5dof_graph.parameter_client import ValueTypeError, format_value, native_value, to_parameter_value


@pytest.mark.parametrize("value, declared, native", [
    (2, ParameterType.PARAMETER_DOUBLE, 2.0),              # nothing lost: an integer for a double
    (15000.0, ParameterType.PARAMETER_DOUBLE, 15000.0),
    (3, ParameterType.PARAMETER_INTEGER, 3),
    (True, ParameterType.PARAMETER_BOOL, True),
    ("pd", ParameterType.PARAMETER_STRING, "pd"),
    (2, ParameterType.PARAMETER_STRING, "2"),               # a name that YAML read as a number
    (True, ParameterType.PARAMETER_STRING, "true"),
    ([1, 2.5], ParameterType.PARAMETER_DOUBLE_ARRAY, [1.0, 2.5]),
    (["a", "b"], ParameterType.PARAMETER_STRING_ARRAY, ["a", "b"]),
])
def test_a_value_goes_as_the_declared_type_and_comes_back_the_same(value, declared, native):
    message = to_parameter_value(value, declared)
    assert message.type == declared
    back = native_value(message)
    assert back == native and type(back) is type(native)


@pytest.mark.parametrize("value, declared, message", [
    (True, ParameterType.PARAMETER_INTEGER, "expected an integer, got True"),   # a bool is no integer here
    ("fast", ParameterType.PARAMETER_DOUBLE, "expected a number, got 'fast'"),
    (2.5, ParameterType.PARAMETER_INTEGER, "expected an integer, got 2.5"),
    ([1, True], ParameterType.PARAMETER_INTEGER_ARRAY, "expected a list of integers, got [1, True]"),
    ("x", ParameterType.PARAMETER_BOOL, "expected true or false, got 'x'"),
])
def test_a_value_of_another_type_is_refused_saying_what_is_needed(value, declared, message):
    with pytest.raises(ValueTypeError, match=f"^{message.replace('[', '.').replace(']', '.')}$"):
        to_parameter_value(value, declared)


def test_get_prints_as_ros2_param_get_does():
    assert format_value(to_parameter_value(2.0, ParameterType.PARAMETER_DOUBLE)) == "Double value is: 2.0"
    assert format_value(to_parameter_value("pd", ParameterType.PARAMETER_STRING)) == "String value is: pd"
    from rcl_interfaces.msg import ParameterValue

    assert format_value(ParameterValue()) == "Parameter not set."
    assert native_value(ParameterValue()) is None
