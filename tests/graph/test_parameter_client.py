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
    ([True, 2.0], ParameterType.PARAMETER_DOUBLE_ARRAY, "expected a list of numbers [1.0, 2.0], got [True, 2.0]"),
    (["a", 2], ParameterType.PARAMETER_DOUBLE_ARRAY, "expected a list of numbers [1.0, 2.0], got ['a', 2.0]"),
])
def test_a_value_of_another_type_is_refused_saying_what_is_needed(value, declared, message):
    with pytest.raises(ValueTypeError, match=f"^{message.replace('[', '.').replace(']', '.')}$"):
        to_parameter_value(value, declared)


@pytest.mark.parametrize("value, declared, line", [
    (True, ParameterType.PARAMETER_BOOL, "Boolean value is: True"),
    (3, ParameterType.PARAMETER_INTEGER, "Integer value is: 3"),
    (2.5, ParameterType.PARAMETER_DOUBLE, "Double value is: 2.5"),
    ("pd", ParameterType.PARAMETER_STRING, "String value is: pd"),
    ([b"a"], ParameterType.PARAMETER_BYTE_ARRAY, "Byte values are: [b'a']"),
    ([True, False], ParameterType.PARAMETER_BOOL_ARRAY, "Boolean values are: [True, False]"),
    ([1, 2], ParameterType.PARAMETER_INTEGER_ARRAY, "Integer values are: [1, 2]"),
    ([1.0, 2.0], ParameterType.PARAMETER_DOUBLE_ARRAY, "Double values are: [1.0, 2.0]"),
    (["a", "b"], ParameterType.PARAMETER_STRING_ARRAY, "String values are: ['a', 'b']"),
])
def test_each_type_is_labelled_as_ros2_param_get_labels_it(value, declared, line):
    """ros2 param get's label of each type (its arrays printed as lists)."""
    assert format_value(to_parameter_value(value, declared)) == line


def test_get_prints_as_ros2_param_get_does():
    assert format_value(to_parameter_value(2.0, ParameterType.PARAMETER_DOUBLE)) == "Double value is: 2.0"
    assert format_value(to_parameter_value("pd", ParameterType.PARAMETER_STRING)) == "String value is: pd"
    from rcl_interfaces.msg import ParameterValue

    assert format_value(ParameterValue()) == "Parameter not set."
    assert native_value(ParameterValue()) is None


@pytest.mark.ros
def test_the_client_lists_gets_describes_and_sets_a_real_nodes_parameters():
    """Against a node's own parameter services over DDS in this process: the names sorted and by prefix, the values
    of the declared names only, each declared type (0 for an undeclared name), a set accepted and read back, a set
    refused with the node's reason and the value kept."""
    import rclpy
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.executors import SingleThreadedExecutor

    from graph_helpers import free_domain
    from pm5dof_graph.parameter_client import ParameterClient

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(free_domain()))
    try:
        target = rclpy.create_node("target", namespace="/probe", context=context)
        target.declare_parameter("kp", 2.0)
        target.declare_parameter("law", "pd")
        target.declare_parameter("gains.kv", [1.0, 2.0])
        target.declare_parameter("steps", 3)
        target.declare_parameter("enabled", False)
        target.add_on_set_parameters_callback(lambda parameters: SetParametersResult(
            successful=all(p.name != "law" or p.value != "bad" for p in parameters), reason="law 'bad' is unknown"))
        caller = rclpy.create_node("caller", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(target)
        executor.add_node(caller)
        client = ParameterClient(caller, "/probe/target")

        def answer(future):
            executor.spin_until_future_complete(future, timeout_sec=30)
            assert future.done(), "no answer within 30 s"
            return future.result()

        assert client.wait_ready(30.0) and client.ready()  # discovery runs in DDS's threads: no spin needed
        names = answer(client.list())
        assert [n for n in names if n != "use_sim_time" and not n.startswith("start_type")] == [
            "enabled", "gains.kv", "kp", "law", "steps"]
        assert answer(client.list(["gains"])) == ["gains.kv"]
        values = answer(client.get(["kp", "law", "nonesuch", "gains.kv", "enabled"]))
        assert {name: native_value(value) for name, value in values.items()} == {
            "kp": 2.0, "law": "pd", "gains.kv": [1.0, 2.0], "enabled": False}
        assert {name: native_value(value) for name, value in answer(client.get(["steps", "enabled"])).items()} == {
            "steps": 3, "enabled": False}  # all declared: one call
        assert [answer(client.describe(name)) for name in ("kp", "law", "steps", "gains.kv", "nonesuch")] == [
            ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_INTEGER,
            ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_NOT_SET]
        assert answer(client.set("kp", to_parameter_value(5, ParameterType.PARAMETER_DOUBLE))) == (True, "")
        assert target.get_parameter("kp").value == 5.0
        assert answer(client.set("law", to_parameter_value("bad", ParameterType.PARAMETER_STRING))) == (
            False, "law 'bad' is unknown")
        assert target.get_parameter("law").value == "pd"
        executor.shutdown()
        caller.destroy_node()
        target.destroy_node()
    finally:
        rclpy.shutdown(context=context)
