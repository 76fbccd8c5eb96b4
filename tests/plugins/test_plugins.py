"""Plug-ins without processes (issue 32): the registry and its errors, a law's own parameters, activation and
failures in the plain loop, and the tool-path signal (its derivatives, its start, its pre-flight refusals)."""
from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest
import yaml
from bounds_helpers import assert_bounds

from pm5dof_control.laws import LAWS, LawError, law_class
from pm5dof_control.paper_laws import ComputedTorque, DynamicFeedforward, JointPD
from pm5dof_fk.estimators import ESTIMATORS
from pm5dof_graph import plugins
from pm5dof_graph.params import ConfigError
from pm5dof_loop.graph import load_config
from pm5dof_loop.simulation import simulate_scenario
from pm5dof_plant import Mechanism, WorkspaceError
from pm5dof_plant.scenario import run_files
from pm5dof_trajectory import check_trajectory
from pm5dof_trajectory.signals import SIGNALS, SignalContext, signal_class

MECHANISM = Mechanism.from_config()


@pytest.fixture
def fresh_registry():
    """The registry read again (a test adds a distribution or a module to the path), and read again after."""
    plugins.registered.cache_clear()
    plugins.load.cache_clear()
    yield
    plugins.registered.cache_clear()
    plugins.load.cache_clear()


@pytest.fixture
def user_module(tmp_path, monkeypatch, fresh_registry):
    """Write a module of a user's in a folder of their own and work from there (as ``package.module:Class``
    is imported: the current directory first on the path)."""
    monkeypatch.chdir(tmp_path)
    written = []

    def write(name: str, text: str):
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(text))
        written.append(name)
        return name

    yield write
    for name in written:
        sys.modules.pop(name, None)
    if str(tmp_path) in sys.path:
        sys.path.remove(str(tmp_path))


# ----------------------------------------------------------------------------- the registry
def test_the_papers_laws_estimators_and_signals_come_through_the_entry_point_groups():
    """No special case: the paper's classes are found in the groups, under the distributions that ship them."""
    from importlib.metadata import entry_points

    laws = {entry.name: entry.value for entry in entry_points(group="pm5dof.laws")}
    assert {name: laws[name] for name in ("pd", "feedforward", "computed_torque")} == {
        "pd": "pm5dof_control.paper_laws:JointPD", "feedforward": "pm5dof_control.paper_laws:DynamicFeedforward",
        "computed_torque": "pm5dof_control.paper_laws:ComputedTorque"}
    assert (law_class("pd"), law_class("feedforward"), law_class("computed_torque")) == (
        JointPD, DynamicFeedforward, ComputedTorque)
    assert {"dnn", "newton", "hybrid"} <= set(ESTIMATORS.names())
    assert {"sinusoid", "tool_path"} <= set(SIGNALS.names())
    assert LAWS.registered()["pd"].distribution == "pm5dof_control"


def test_an_unknown_name_lists_the_registered_ones_and_the_nearest():
    with pytest.raises(plugins.PluginError) as error:
        LAWS.load("feedforwrd")
    assert str(error.value) == ("unknown control law 'feedforwrd'; the registered ones are: computed_torque, "
                                "feedforward, pd; did you mean 'feedforward'? (or name a class as "
                                "package.module:Class)")
    with pytest.raises(plugins.PluginError, match="unknown forward-kinematics estimator 'newtn'.*'newton'"):
        ESTIMATORS.load("newtn")


def test_a_plug_in_that_fails_to_import_is_one_line_naming_its_module_and_exception(user_module):
    user_module("broken_law", "import numpy\nimport no_such_module_here\n")
    with pytest.raises(plugins.PluginError) as error:
        law_class("broken_law:Law")
    assert str(error.value) == ("control law broken_law:Law: module 'broken_law' failed to import: "
                                "ModuleNotFoundError: No module named 'no_such_module_here'")
    user_module("raising_law", "raise RuntimeError('the plug-in is broken')\n")
    with pytest.raises(plugins.PluginError, match="module 'raising_law' failed to import: RuntimeError: the plug-in"):
        law_class("raising_law:Law")
    user_module("not_a_law", "class Law:\n    name = 'odd'\n")
    with pytest.raises(plugins.PluginError, match="is not a subclass of pm5dof_control.laws.ControlLaw"):
        law_class("not_a_law:Law")
    with pytest.raises(plugins.PluginError, match="module 'not_a_law' has no 'Missing'"):
        law_class("not_a_law:Missing")


def test_a_plug_in_without_a_name_is_refused_and_so_is_a_class_that_gives_none(user_module):
    """An empty name (or none) asks for one, listing the registered ones; a class named by its module whose name
    attribute is empty, or not a string, names no plug-in."""
    for name in ("", None):
        with pytest.raises(plugins.PluginError) as error:
            LAWS.load(name)
        assert str(error.value) == "a control law needs a name; the registered ones are: computed_torque, " \
                                   "feedforward, pd"
    user_module("nameless_laws", """
        from pm5dof_control.laws import ControlLaw

        class Empty(ControlLaw):
            name = ""

        class Numbered(ControlLaw):
            name = 7
        """)
    for reference in ("nameless_laws:Empty", "nameless_laws:Numbered"):
        with pytest.raises(plugins.PluginError) as error:
            law_class(reference)
        assert str(error.value) == (f"control law {reference}: the class has no 'name' (a plug-in names itself "
                                    f"in it)")


def test_a_module_beside_the_user_comes_before_one_of_the_same_name_on_the_path(tmp_path, monkeypatch,
                                                                                 user_module):
    """``package.module:Class`` is imported from the current directory first, as uvicorn's --app-dir: a module of
    the same name elsewhere on the path is not the one loaded."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "twin_law.py").write_text("from pm5dof_control.laws import ControlLaw\n\n\n"
                                           "class Law(ControlLaw):\n    name = 'the_other'\n")
    monkeypatch.syspath_prepend(str(elsewhere))
    user_module("twin_law", """
        from pm5dof_control.laws import ControlLaw

        class Law(ControlLaw):
            name = "beside_the_user"
        """)
    assert law_class("twin_law:Law").name == "beside_the_user"
    assert sys.path[0] == str(tmp_path)


def _distribution(folder, name: str, group: str, entries: dict[str, str]) -> None:
    """An installed distribution as pip leaves one: a dist-info folder with its entry points."""
    info = folder / f"{name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in entries.items()))


def test_two_plug_ins_with_one_name_are_refused_naming_both(tmp_path, monkeypatch, fresh_registry):
    _distribution(tmp_path, "someones_laws", "pm5dof.laws", {"pd": "someones_laws.pd:BetterPD"})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(plugins.PluginError) as error:
        LAWS.registered()
    message = str(error.value)
    assert message.startswith("two control laws are registered as 'pd': ")
    assert "pm5dof_control.paper_laws:JointPD (from pm5dof_control)" in message
    assert "someones_laws.pd:BetterPD (from someones_laws)" in message


def test_a_class_must_say_the_name_it_is_registered_under(tmp_path, monkeypatch, user_module):
    user_module("named_wrong", """
        from pm5dof_control.laws import ControlLaw

        class Law(ControlLaw):
            name = "something_else"
        """)
    _distribution(tmp_path, "named_wrong_dist", "pm5dof.laws", {"mine": "named_wrong:Law"})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(plugins.PluginError, match="names itself 'something_else' in 'name'; the entry point and the "
                                                  "class must agree"):
        law_class("mine")
    user_module("taken_name", """
        from pm5dof_control.laws import ControlLaw

        class Law(ControlLaw):
            name = "pd"
        """)
    with pytest.raises(plugins.PluginError, match="names itself 'pd', which is registered to "
                                                  "pm5dof_control.paper_laws:JointPD"):
        law_class("taken_name:Law")


# ----------------------------------------------------------------------------- a law's parameters
GAINED = """
    import numpy as np
    from pm5dof_control.laws import ControlLaw
    from pm5dof_graph.params import Param

    class Gained(ControlLaw):
        name = "gained"
        parameters = (Param("gain", default=2.0, positive=True, description="a factor on PD"),)

        def compute(self, sample):
            lengths, rates = self.mechanism.leg_state(sample.q_d, sample.qd_d)
            pd = self.kp * (lengths - sample.lengths) + self.kv * (rates - sample.length_rates)
            return self.params["gain"] * pd
    """


def test_a_node_declares_every_registered_plug_ins_parameters_and_leaves_out_one_that_fails_unless_named(
        tmp_path, monkeypatch, user_module):
    """The controller's law parameters: every registered law's, and a ``package.module:Class``'s when its values
    name it; names that are no name (empty, None, a number) are passed over; a registered law whose module fails
    to import is left out, unless the values name it: then its error is the node's."""
    user_module("gained_law", GAINED)
    user_module("broken_registered", "raise RuntimeError('broken on import')\n")
    _distribution(tmp_path, "gained_dist", "pm5dof.laws", {"gained": "gained_law:Gained",
                                                          "broken": "broken_registered:Law"})
    monkeypatch.syspath_prepend(str(tmp_path))
    declared = {param.name: param for param in LAWS.node_parameters(["pd", "", None, 3])}
    assert set(declared) == {"laws.gained.gain"} and declared["laws.gained.gain"].default == 2.0
    with pytest.raises(plugins.PluginError, match="failed to import: RuntimeError: broken on import"):
        LAWS.node_parameters(["broken"])
    user_module("other_gained", GAINED.replace('name = "gained"', 'name = "gained_too"'))
    named = {param.name for param in LAWS.node_parameters(["other_gained:Gained"])}
    assert named == {"laws.gained.gain", "laws.gained_too.gain"}


def test_a_plug_ins_own_values_refuse_a_name_it_does_not_declare_naming_its_parameters(user_module):
    user_module("gained_law", GAINED)
    cls = law_class("gained_law:Gained")
    assert plugins.own_values(cls, {"gain": 4.0}, "control law 'gained'") == {"gain": 4.0}
    assert plugins.own_values(cls, None, "control law 'gained'") == {"gain": 2.0}  # its default
    with pytest.raises(plugins.PluginError) as error:
        plugins.own_values(cls, {"zeta": 1.0, "gian": 1.0}, "control law 'gained'")
    assert str(error.value) == ("control law 'gained' has no parameter 'gian', 'zeta'; its parameters: gain; did you "
                                "mean 'gain'?")
    with pytest.raises(plugins.PluginError) as error:
        plugins.own_values(JointPD, {"gain": 1.0}, "control law 'pd'")
    assert str(error.value) == "control law 'pd' has no parameter 'gain'; its parameters: none"


def test_a_plug_ins_summary_is_its_description_or_its_docstrings_first_line():
    class Described:
        description = "What it does.\nMore."
        """Not this."""

    class Documented:
        """First line.

        The rest."""

    class Silent:
        pass

    Silent.__doc__ = None
    assert [plugins.summary(cls) for cls in (Described, Documented, Silent)] == ["What it does.", "First line.", ""]


def _params_file(tmp_path, controller: dict):
    path = tmp_path / "extra.yaml"
    path.write_text(yaml.safe_dump({"/**/controller": {"ros__parameters": controller}}))
    return path


def test_a_laws_own_parameters_live_in_its_section_and_a_wrong_one_is_refused(tmp_path, user_module):
    user_module("gained_law", GAINED)
    config = load_config(run_files("case1", [_params_file(tmp_path, {"controller": "gained_law:Gained",
                                                                     "laws": {"gained": {"gain": 3.0}}})]))
    assert config["controller"]["laws.gained.gain"] == 3.0
    with pytest.raises(ConfigError, match=r"unknown parameter 'laws.gained.gian'; did you mean 'laws.gained.gain'"):
        load_config(run_files("case1", [_params_file(tmp_path, {"controller": "gained_law:Gained",
                                                                "laws": {"gained": {"gian": 3.0}}})]))
    with pytest.raises(ConfigError, match=r"laws.gained.gain: must be > 0, got -1.0"):
        load_config(run_files("case1", [_params_file(tmp_path, {"controller": "gained_law:Gained",
                                                                "laws": {"gained": {"gain": -1.0}}})]))
    with pytest.raises(ConfigError, match=r"unknown parameter 'laws.pd.gain'"):  # the paper's pd has none
        load_config(run_files("case1", [_params_file(tmp_path, {"laws": {"pd": {"gain": 1.0}}})]))
    # the gain reaches the law: twice the PD force of the same loop, sample for sample, while the states agree
    doubled = simulate_scenario("case1", "gained_law:Gained", 0.001, params_files=[
        _params_file(tmp_path, {"laws": {"gained": {"gain": 2.0}}})])
    single = simulate_scenario("case1", "pd", 0.001)
    assert np.array_equal(doubled.force, 2.0 * single.force)


def test_a_law_is_activated_at_the_start_and_at_every_switch_to_it_with_that_samples_state(user_module):
    user_module("counting_law", """
        from pm5dof_control.paper_laws import JointPD

        EVENTS = []

        class Counting(JointPD):
            name = "counting"

            def on_activate(self, sample):
                EVENTS.append(("on", sample.k, round(sample.t, 9), sample.lengths.tolist()))

            def on_deactivate(self):
                EVENTS.append(("off",))
        """)
    result = simulate_scenario("case1", "counting_law:Counting", 0.05,
                               switches=[(0.01, "pd"), (0.02, "counting_law:Counting"), (0.04, "pd")])
    from counting_law import EVENTS

    assert [event[:3] for event in EVENTS] == [("on", 0, 0.0), ("off",), ("on", 20, 0.02), ("off",)]
    lengths = MECHANISM.leg_lengths(result.truth[20])
    assert np.allclose(EVENTS[2][3], lengths, rtol=0, atol=1e-15)  # the machine's state at the switch


def test_a_law_that_raises_stops_the_loop_naming_it_and_the_sample(user_module):
    user_module("boom_law", """
        from pm5dof_control.paper_laws import JointPD

        class Boom(JointPD):
            name = "boom"

            def compute(self, sample):
                if sample.k == 7:
                    raise ZeroDivisionError("the law's own bug")
                return super().compute(sample)
        """)
    with pytest.raises(LawError) as error:
        simulate_scenario("case1", "boom_law:Boom", 0.02)
    assert str(error.value) == "law 'boom' raised at sample 7 (t = 0.007 s): ZeroDivisionError: the law's own bug"
    assert isinstance(error.value.__cause__, ZeroDivisionError)


def test_a_law_that_returns_the_wrong_shape_or_nan_is_refused_by_the_guard_and_counted(user_module):
    user_module("sloppy_law", """
        import numpy as np
        from pm5dof_control.paper_laws import JointPD

        class Sloppy(JointPD):
            name = "sloppy"

            def compute(self, sample):
                if 10 <= sample.k < 15:
                    return np.zeros(3)
                if 20 <= sample.k < 22:
                    return np.full(5, np.nan)
                return super().compute(sample)
        """)
    result = simulate_scenario("case1", "sloppy_law:Sloppy", 0.03)
    assert result.rejected == 7
    assert all(np.array_equal(result.force[k], result.force[9]) for k in range(10, 15))  # the last one held
    assert all(np.array_equal(result.force[k], result.force[19]) for k in (20, 21))
    assert not np.array_equal(result.force[15], result.force[9])


# ----------------------------------------------------------------------------- the tool path
POCKET = run_files("pocket")


def pocket():
    return signal_class("tool_path").build(SignalContext("pocket", np.array([0.0, 0.0, -0.6, 0.0, 0.0])),
                                           {"path": "pocket.csv", "feed": 0.05, "angular_feed": 0.5,
                                            "spacing": 0.002, "timing": "feed"})  # the constant feed's spline


def test_the_tool_paths_derivatives_are_those_of_its_pose_and_continuous():
    """qd_d and qdd_d against central differences of q_d and qd_d everywhere on the path, and no step anywhere:
    neighbouring samples 1e-6 s apart differ by O(1e-6) in every derivative (a C2 spline would not, at its ends)."""
    signal = pocket()
    times = np.linspace(0.0, signal.duration + 0.5, 4001)
    step = 1e-6
    q0, qd0, _ = signal.evaluate_many(times - step)
    q1, qd1, _ = signal.evaluate_many(times + step)
    q, qd, qdd = signal.evaluate_many(times)
    inside = times > step
    assert np.allclose(((q1 - q0) / (2 * step))[inside], qd[inside], rtol=0, atol=1e-7)
    assert np.allclose(((qd1 - qd0) / (2 * step))[inside], qdd[inside], rtol=0, atol=2e-5)
    for t in (0.0, signal.duration):  # where it starts from rest and where it stops to hold: no step (the jerk,
        before, after = signal.evaluate(t - 1e-9), signal.evaluate(t + 1e-9)  # ~500 m/s^3, times 1e-9 s)
        assert np.allclose(before[1], after[1], atol=1e-12) and np.allclose(before[2], after[2], atol=1e-6)
    one = np.array([signal.evaluate(t)[0] for t in times[::400]])
    assert np.allclose(one, q[::400], rtol=0, atol=1e-15)  # one sample at a time and a batch agree


def test_the_tool_path_starts_at_the_initial_pose_at_rest_passes_its_waypoints_and_holds_the_last():
    signal = pocket()
    q, qd, qdd = signal.evaluate(0.0)
    assert np.array_equal(q, [0.0, 0.0, -0.6, 0.0, 0.0]) and not qd.any() and not qdd.any()
    waypoints = np.loadtxt(signal.path, delimiter=",", comments="#", skiprows=3)
    at_knots = signal.evaluate_many(signal.times)[0]
    for waypoint in waypoints:  # every row of the file is a knot of the spline, met exactly there
        assert np.min(np.max(np.abs(at_knots - waypoint), axis=1)) < 1e-12
    end, rate, acceleration = signal.evaluate(signal.duration + 3.0)
    assert np.allclose(end, waypoints[-1], atol=1e-15) and not rate.any() and not acceleration.any()
    speed = np.linalg.norm(signal.evaluate_many(np.linspace(1.8, 2.2, 50))[1][:, :3], axis=1)
    assert np.all(np.abs(speed - 0.05) < 0.05 * 1e-3)  # mid-way along the outer loop's long side: the feed


def test_timed_poses_are_met_at_their_times_and_approached_from_the_initial_pose(tmp_path):
    path = tmp_path / "timed.yaml"
    path.write_text(yaml.safe_dump({"waypoints": [
        {"t": 1.0, "x": 0.0, "y": 0.0, "z": -0.62, "alpha": 0.0, "beta": 0.0},
        {"t": 2.0, "x": 0.02, "y": 0.0, "z": -0.62, "alpha": 0.1, "beta": 0.0},
        {"t": 3.5, "x": 0.02, "y": 0.02, "z": -0.63, "alpha": 0.1, "beta": -0.05}]}))
    start = np.array([0.0, 0.0, -0.6, 0.0, 0.0])
    signal = signal_class("tool_path").build(SignalContext("timed", start), {"path": str(path), "feed": 0.02,
                                                                            "angular_feed": 0.5, "spacing": 0.002})
    assert np.array_equal(signal.evaluate(0.0)[0], start) and signal.duration == 3.5
    assert np.allclose(signal.evaluate(2.0)[0], [0.02, 0.0, -0.62, 0.1, 0.0], rtol=0, atol=1e-14)
    assert "on the way to waypoint 2" in signal.locate(1.5)
    assert signal.locate(0.5) == ", on the approach from the initial pose to waypoint 1"


def _tool_path(tmp_path, text: str | None, initial=(0.0, 0.0, -0.6, 0.0, 0.0), name: str = "path.csv",
               **settings):
    """The tool path of a file ``name`` holding ``text`` (None: no file), from ``initial``, and the file."""
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    values = {"path": str(path), "feed": 0.02, "angular_feed": 0.5, "spacing": 0.002, **settings}
    return signal_class("tool_path").build(SignalContext("p", None if initial is None else np.array(initial)),
                                           values), path


@pytest.mark.parametrize("text, message", [
    ("x,y,z,alpha,beta\n0,0,-0.62,0,0\n0.01,0,-0.62,0,oops\n", "line 3: beta = 'oops' is not a number"),
    ("t,x,y,z,alpha,beta\n1,0,0,-0.62,0,0\n1,0.01,0,-0.62,0,0\n",
     "line 3: t = 1 s does not come after the row before's 1 s"),
    ("t,x,y,z,alpha,beta\n0,0.01,0,-0.62,0,0\n1,0.02,0,-0.62,0,0\n",
     "line 2: the path starts at t = 0 s at [0.01, 0.0, -0.62, 0.0, 0.0], but the machine starts at"),
    ("x,y,z,alpha,beta\n0,0,-0.62,0,0\n0,0,-0.62,0,0\n", "line 3: the waypoint repeats the one before it"),
    ("x,y,z,alpha\n0,0,-0.62,0\n", "line 2: the columns are t (optional), x, y, z, alpha, beta; missing: beta"),
    ("x,y,z,alpha,beta\n0,0,-0.62,0\n", "line 2: 4 values for the 5 columns of line 1"),
])
def test_a_wrong_tool_path_file_is_refused_naming_its_line(tmp_path, text, message):
    with pytest.raises(ConfigError) as error:
        _tool_path(tmp_path, text)
    assert f"tool path {tmp_path / 'path.csv'}, {message}" in str(error.value)


@pytest.mark.parametrize("entries, number", [
    ("[{t: 1, x: 0, y: 0, z: -0.62, alpha: 0, beta: 0}, {x: 0.01, y: 0, z: -0.62, alpha: 0, beta: 0}]", 2),
    ("[{x: 0, y: 0, z: -0.62, alpha: 0, beta: 0}, {t: 1, x: 0.01, y: 0, z: -0.62, alpha: 0, beta: 0}]", 2),
    ("[{t: 1, x: 0, y: 0, z: -0.62, alpha: 0, beta: 0}, {t: 2, x: 0.01, y: 0, z: -0.62, alpha: 0, beta: 0},"
     " {x: 0.02, y: 0, z: -0.62, alpha: 0, beta: 0}]", 3)])
def test_times_on_some_rows_only_are_refused_naming_the_first_row_that_differs(tmp_path, entries, number):
    path = tmp_path / "path.yaml"
    with pytest.raises(ConfigError) as error:
        _tool_path(tmp_path, f"waypoints: {entries}\n", name=path.name)
    assert str(error.value) == (f"tool path {path}, waypoint {number}: give t on every row or on none (timed poses "
                                f"or waypoints)")


def test_a_timed_path_from_the_initial_pose_holds_it_until_its_first_time_and_refuses_a_time_before_zero(tmp_path):
    """A first row at the initial pose: at t = 0 it is the path's start (nothing added); at t = 0.5 the path is at
    the initial pose at 0 and at 0.5, at rest at 0; at t = -1 it is refused naming its line. One row alone: the pose
    held for the second it lasts."""
    start = (0.0, 0.0, -0.6, 0.0, 0.0)
    row = "0,0,-0.6,0,0"
    at_zero, _ = _tool_path(tmp_path, f"t,x,y,z,alpha,beta\n0,{row}\n1,0.01,0,-0.6,0,0\n")
    assert list(at_zero.times) == [0.0, 1.0] and np.allclose(at_zero.evaluate(1.0)[0], [0.01, 0, -0.6, 0, 0])
    later, _ = _tool_path(tmp_path, f"t,x,y,z,alpha,beta\n0.5,{row}\n1.5,0.01,0,-0.6,0,0\n")
    assert list(later.times) == [0.0, 0.5, 1.5] and later.owners == [0, 1, 2]
    assert np.allclose(later.evaluate(0.0)[0], start, rtol=0, atol=1e-12) and not later.evaluate(0.0)[1].any()
    assert np.allclose(later.evaluate(0.5)[0], start, rtol=0, atol=1e-12)
    with pytest.raises(ConfigError) as error:
        _tool_path(tmp_path, f"t,x,y,z,alpha,beta\n-1,{row}\n1,0.01,0,-0.6,0,0\n")
    assert str(error.value) == f"tool path {tmp_path / 'path.csv'}, line 2: t = -1 s is before the run's start"
    alone, _ = _tool_path(tmp_path, f"t,x,y,z,alpha,beta\n0,{row}\n")
    assert alone.duration == 1.0
    for t in (0.0, 0.5, 1.0, 3.0):
        q, qd, qdd = alone.evaluate(t)
        assert np.allclose(q, start, atol=1e-12) and not qd.any() and np.allclose(qdd, 0, atol=1e-9), t


def test_at_a_constant_feed_each_stretch_takes_its_distance_or_its_turn_and_the_approach_is_one(tmp_path):
    """``timing: feed``: a stretch takes max(distance / feed, turn / angular_feed) (the turn the larger change of
    alpha and beta); the approach from the initial pose is a stretch of its own, owned by no row (0), and none is
    added when the first waypoint is the initial pose; a waypoint repeating the one before is refused."""
    start = (0.0, 0.0, -0.6, 0.1, 0.05)
    rows = "x,y,z,alpha,beta\n0,0,-0.6,0.1,0.05\n0,0,-0.6,0.35,0.1\n0.01,0,-0.6,0.35,0.1\n"
    at_start, _ = _tool_path(tmp_path, rows, initial=start, timing="feed", spacing=0.0)
    assert np.allclose(at_start.times, [0.0, 0.25 / 0.5, 0.5 + 0.01 / 0.02], rtol=0, atol=1e-12)
    assert at_start.owners == [1, 2, 3]
    assert np.allclose(at_start.evaluate(0.5)[0], [0, 0, -0.6, 0.35, 0.1], atol=1e-12)
    elsewhere, _ = _tool_path(tmp_path, rows, initial=(0.0, 0.0, -0.61, 0.1, 0.05), timing="feed", spacing=0.0)
    assert np.allclose(elsewhere.times, [0.0, 0.5, 1.0, 1.5], rtol=0, atol=1e-12)  # 1 cm down at 20 mm/s first
    assert elsewhere.owners == [0, 1, 2, 3]
    # divided every 2 mm: the 10 mm line in five equal pieces, the turn on the spot in one
    divided, _ = _tool_path(tmp_path, rows, initial=start, timing="feed", spacing=0.002)
    assert np.allclose(divided.times, [0.0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0], rtol=0, atol=1e-12)
    assert divided.owners == [1, 2, 3, 3, 3, 3, 3]
    q, qd, qdd = divided.evaluate(divided.duration)  # at its end exactly: the last waypoint, at rest
    assert np.array_equal(q, [0.01, 0, -0.6, 0.35, 0.1]) and not qd.any() and not qdd.any()
    with pytest.raises(ConfigError) as error:
        _tool_path(tmp_path, rows + "0.01,0,-0.6,0.35,0.1\n", initial=start, timing="feed")
    assert str(error.value).startswith(f"tool path {tmp_path / 'path.csv'}, line 5: the waypoint repeats the one "
                                       f"before it")


def test_a_planned_path_passes_every_waypoint_from_where_the_machine_is_or_from_its_first(tmp_path):
    """Planned (stopping at each waypoint): the path passes through every waypoint, a first one 1 mm from the
    initial pose included (approached), and one at the initial pose is where it starts; with no initial pose it
    starts at its first waypoint."""
    rows = "x,y,z,alpha,beta\n0.001,0,-0.6,0,0\n0.02,0,-0.6,0,0\n0.02,0.02,-0.6,0,0\n"
    waypoints = np.array([[0.001, 0, -0.6, 0, 0], [0.02, 0, -0.6, 0, 0], [0.02, 0.02, -0.6, 0, 0]])
    for initial, first in (((0.0, 0.0, -0.6, 0.0, 0.0), (0.0, 0.0, -0.6, 0.0, 0.0)), (None, waypoints[0]),
                           ((0.001, 0.0, -0.6, 0.0, 0.0), waypoints[0])):
        signal, _ = _tool_path(tmp_path, rows, initial=initial)
        times = np.linspace(0.0, signal.duration, 20001)
        q, _, _ = signal.evaluate_many(times)
        assert np.allclose(q[0], first, rtol=0, atol=1e-12), initial
        for waypoint in waypoints:
            assert np.min(np.linalg.norm(q - waypoint, axis=1)) < 1e-6, (initial, waypoint)
    approached, _ = _tool_path(tmp_path, rows)
    at_first, _ = _tool_path(tmp_path, rows, initial=waypoints[0])
    assert approached.duration > at_first.duration  # the approach of 1 mm is a move of its own
    # 1 mm off a start away from the origin is no closer (the test is absolute, to 1e-9 m)
    far, _ = _tool_path(tmp_path, "x,y,z,alpha,beta\n0.011,0,-0.6,0,0\n0.02,0,-0.6,0,0\n",
                        initial=(0.01, 0.0, -0.6, 0.0, 0.0))
    q, _, _ = far.evaluate_many(np.linspace(0.0, far.duration, 20001))
    assert np.min(np.linalg.norm(q - [0.011, 0, -0.6, 0, 0], axis=1)) < 1e-6
    assert far.report() and approached.report()  # the planner's lines: each move, where a limit holds the feed
    assert far.locate(0.0) == ", on the way to waypoint 1 (line 2 of path.csv)"
    assert far.duration < 1.0  # a path shorter than a second: held from its end on
    for t in (far.duration, far.duration + 0.001, far.duration + 1.0):
        assert far.locate(t) == ", holding the last waypoint", t


def test_a_constant_feed_path_says_where_it_is_and_is_at_rest_before_its_start_and_after_its_end(tmp_path):
    rows = "x,y,z,alpha,beta\n0,0,-0.6,0,0\n0.01,0,-0.6,0,0\n0.01,0.01,-0.6,0,0\n"
    signal, _ = _tool_path(tmp_path, rows, initial=(0.0, 0.0, -0.61, 0.0, 0.0), timing="feed", spacing=0.0)
    assert list(signal.owners) == [0, 1, 2, 3] and signal.report() == []
    assert signal.locate(0.1) == ", on the approach from the initial pose to waypoint 1 (line 2 of path.csv)"
    assert signal.locate(0.75) == ", on the way to waypoint 2 (line 3 of path.csv)"
    assert signal.locate(1.2) == ", on the way to waypoint 3 (line 4 of path.csv)"
    for t in (signal.duration, signal.duration + 2.0):
        assert signal.locate(t) == ", holding the last waypoint (waypoint 3 (line 4 of path.csv))"
    q, qd, qdd = signal.evaluate_many(np.array([-1.0, 0.0, signal.duration, signal.duration + 1.0]))
    assert np.array_equal(q[:2], [[0.0, 0.0, -0.61, 0.0, 0.0]] * 2) and np.array_equal(q[2:], [[0.01, 0.01, -0.6,
                                                                                                  0.0, 0.0]] * 2)
    assert not qd.any() and not qdd.any()


@pytest.mark.parametrize("text, message", [
    ("waypoints: []\n", "expected 'waypoints:', a list of mappings with keys x, y, z, alpha, beta"),
    ("waypoints: {x: 0}\n", "expected 'waypoints:', a list of mappings"),
    ("points: [{x: 0}]\n", "expected 'waypoints:', a list of mappings"),
    ("waypoints: [{x: 0, y: 0, z: -0.62, alpha: 0, beta: 0, gamma: 0}]\n",
     "waypoint 1: the columns are t (optional), x, y, z, alpha, beta; unknown: gamma"),
    ("waypoints: [{x: 0, y: 0, z: -0.62, alpha: 0, beta: 0}, 7]\n",
     "waypoint 2: expected a mapping with keys x, y, z, alpha, beta"),
])
def test_a_wrong_yaml_tool_path_is_refused_naming_its_waypoint(tmp_path, text, message):
    path = tmp_path / "path.yaml"
    with pytest.raises(ConfigError) as error:
        _tool_path(tmp_path, text, name=path.name)
    assert str(error.value).startswith(f"tool path {path}") and message in str(error.value), str(error.value)


# the tool path's own settings: (lowest accepted, highest accepted, lowest refused, highest refused)
TOOL_PATH_BOUNDS = {"feed": (1e-9, 2.0, 0.0, 2.5), "angular_feed": (1e-9, 20.0, 0.0, 25.0),
                    "spacing": (0.0, 1.0, -0.5, 1.5), "corner_tolerance": (0.0, 0.01, -0.005, 0.015)}


@pytest.mark.parametrize("name", sorted(TOOL_PATH_BOUNDS))
def test_each_tool_path_setting_is_accepted_at_its_bounds_and_refused_past_them(name):
    from pm5dof_trajectory.tool_path import ToolPathSignal

    assert_bounds(ToolPathSignal, "tool path", {"path": "p.csv"}, name, *TOOL_PATH_BOUNDS[name])


def test_a_tool_path_that_names_only_its_file_gets_the_documented_settings():
    """What a user's path file gets for the settings it leaves out: 20 mm/s along the path, 0.5 rad/s of turn,
    planned at the machine's limits with a stop at every waypoint, stretches of 2 mm at a constant feed; a timing
    that is neither is refused naming both."""
    from pm5dof_trajectory.tool_path import ToolPathSignal

    values = plugins.own_values(ToolPathSignal, {"path": "p.csv"}, "tool path")
    assert {name: values[name] for name in ("feed", "angular_feed", "timing", "corner_tolerance", "spacing")} == {
        "feed": 0.02, "angular_feed": 0.5, "timing": "planned", "corner_tolerance": 0.0, "spacing": 0.002}
    with pytest.raises(ConfigError, match="tool path: timing: expected one of planned, feed"):
        plugins.own_values(ToolPathSignal, {"path": "p.csv", "timing": "fast"}, "tool path")
    with pytest.raises(plugins.PluginError, match="parameter 'path' needs a value"):
        plugins.own_values(ToolPathSignal, {}, "tool path")


def test_a_missing_tool_path_says_where_it_was_looked_for(tmp_path):
    from pm5dof_graph.params import config_dir

    with pytest.raises(ConfigError) as error:
        _tool_path(tmp_path, None, name="gone.csv")
    assert str(error.value) == (f"tool path {tmp_path / 'gone.csv'}: no such file (a relative signal.path is looked "
                                f"for in {config_dir() / 'signals'} and the current directory)")


def test_the_tool_path_kind_says_what_it_is_and_a_path_beyond_the_force_limit_how_to_slow_it(tmp_path):
    from pm5dof_graph.plugins import summary
    from pm5dof_trajectory.tool_path import ToolPathSignal

    assert summary(ToolPathSignal) == ("a tool path from a file (CSV or YAML: timed poses, or waypoints at a feed), "
                                       "a C4 quintic spline")
    path = tmp_path / "short.csv"
    path.write_text("x,y,z,alpha,beta\n0,0,-0.62,0,0\n0.02,0,-0.62,0,0\n")
    signal = signal_class("tool_path").build(SignalContext("short", np.array([0.0, 0.0, -0.6, 0.0, 0.0])),
                                             {"path": str(path), "feed": 0.02, "angular_feed": 0.5, "spacing": 0.002})
    with pytest.raises(WorkspaceError) as error:
        check_trajectory(signal, MECHANISM, signal.duration, 0.001, force_limit=10.0)  # less than holding it takes
    message = str(error.value)
    assert "beyond the force limit of 10 N" in message
    assert message.endswith("; lower signal.feed (or space the timed poses further apart)")


def test_the_pre_flight_refusal_names_the_first_time_and_the_waypoint_that_fails(tmp_path):
    path = tmp_path / "reach.csv"
    path.write_text("x,y,z,alpha,beta\n0,0,-0.62,0,0\n0.1,0,-0.62,0,0\n0.1,0.1,-0.62,0,0\n0.2,0.1,-0.62,0,0\n"
                    "0,0,-0.62,0,0\n")
    signal = signal_class("tool_path").build(SignalContext("reach", np.array([0.0, 0.0, -0.6, 0.0, 0.0])),
                                             {"path": str(path), "feed": 0.05, "angular_feed": 0.5, "spacing": 0.002,
                                              "timing": "feed"})
    crossing = signal.times[np.argmax(signal.poses[:, 0] > 0.15)]  # the knot past the region's x bound
    with pytest.raises(WorkspaceError) as error:
        check_trajectory(signal, MECHANISM, 20.0, 0.001)
    message = str(error.value)
    assert message.startswith("tool path 'reach' (reach.csv, ") and "leaves the configured region at t = " in message
    assert "on the way to waypoint 4 (line 5 of reach.csv): x = 0.15" in message
    t = float(message.split("at t = ")[1].split(" s")[0])
    assert crossing - 0.1 < t <= crossing + 0.001 and signal.evaluate(t)[0][0] > 0.15  # the first sample beyond


def test_the_pocket_scenario_runs_in_the_plain_loop_and_follows_its_path():
    """config/scenarios/pocket.yaml: computed torque on the tool path, the truth within a millimetre."""
    result = simulate_scenario("pocket", "computed_torque", 2.0, fk_method="newton")
    assert np.max(np.abs(result.position_error[:, :3])) < 1e-3
    assert np.array_equal(result.reference[0], [0.0, 0.0, -0.6, 0.0, 0.0])
