"""Config files: the shipped ones load; wrong ones fail with a message naming the file and the key."""
import re
from pathlib import Path

import pytest

from pm5dof_control.laws import load_control
from pm5dof_graph.params import config_dir, default_files
from pm5dof_plant import ConfigError, Mechanism, load_mechanism, load_plant
from pm5dof_plant.scenario import load_scenario, load_scenarios
from pm5dof_trajectory import load_signal, load_signals

MECHANISM = (Path(__file__).resolve().parents[2] / "config" / "mechanism.yaml").read_text()


def write(tmp_path, text, name="mechanism.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_config_is_table_1():
    assert config_dir() == Path(__file__).resolve().parents[2] / "config"
    parameters, limits = load_mechanism()
    assert (parameters.l_total, parameters.H, parameters.R1, parameters.R2) == (1.5, 0.3, 0.6, 0.065)
    masses = (parameters.e1, parameters.e2, parameters.m1, parameters.m2, parameters.m3)
    assert masses == (0.063, 0.75, 34.443, 5.756, 15.0)
    inertias = (parameters.Jc1, parameters.Jc2, parameters.Ixx, parameters.Iyy, parameters.Izz)
    assert inertias == (0.145, 1.079, 0.419, 0.088, 0.419)
    assert (parameters.e3, parameters.g) == (0.0, 9.8)
    assert limits.x == (-0.15, 0.15) and limits.z == (-0.8, -0.5)
    friction, disturbance, integrator = load_plant()
    assert (friction.coulomb, friction.viscous, friction.smoothing_velocity) == (30.0, 200.0, 0.01)
    assert disturbance.amplitude == (500.0, 500.0, 500.0, 0.0, 0.0)
    assert integrator.sample_period == 0.001
    control = load_control()
    assert (control.kp, control.kv) == (20000.0, 400.0)
    assert set(load_signals()) >= {"validation_positioning", "validation_periodic", "control", "fk_motion"}
    assert set(load_scenarios()) >= {"case1", "case2"}


def test_from_yaml_reads_another_file(tmp_path):
    path = write(tmp_path, MECHANISM.replace("m3: 15.0", "m3: 30.0"))
    heavy = Mechanism.from_config(path)
    assert heavy.parameters.m3 == 30.0
    light = Mechanism.from_config()
    q = [0.0, 0.0, -0.65, 0.0, 0.0]
    assert heavy.gravity(q)[2] > light.gravity(q)[2] + 9.8 * 15.0 * 0.999


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("      m1: 34.443        # sleeve mass (kg)\n", ""),
     "no params file gives 'mechanism.m1' \\(kg\\)"),
    (lambda t: t.replace("m2: 5.756", "m2: -5.756"),
     "mechanism.yaml: node 'plant': mechanism.m2: must be > 0, got -5.756"),
    (lambda t: t.replace("R1: 0.6", "R1: big"), "mechanism.R1: expected a number, got 'big'"),
    (lambda t: t.replace("x: [-0.15, 0.15]", "x: [0.15, -0.15]"), r"limits.x: expected \[low, high\] with low < high"),
    (lambda t: t.replace("H: 0.3", "H: .nan"), "mechanism.H: must be finite"),
    (lambda t: t.replace("/**:", "pm5dof:"), "no params file gives 'mechanism.l_total'"),  # not the plant's section
    (lambda t: t.replace("    limits:", "    limitz:"), "no params file gives 'limits.x'"),
    (lambda t: t.replace("m1: 34.443", "m1: 34"), "mechanism.m1: expected a floating-point number, got the integer 34"),
    (lambda t: t + "\n  : [", "not valid YAML"),
])
def test_bad_mechanism_config_names_file_and_key(tmp_path, edit, message):
    """The library's loader checks the parameters it reads, naming the file and the key."""
    path = write(tmp_path, edit(MECHANISM))
    with pytest.raises(ConfigError, match=message) as error:
        Mechanism.from_config(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("m3: 15.0", "m3: 15.0\n      m4: 2.0"), "unknown parameter 'mechanism.m4'"),
    (lambda t: t.replace("/**:", "pm5dof:"), "section 'pm5dof' matches no node"),  # of a node named pm5dof
    (lambda t: t.replace("    limits:", "    limitz:"), "unknown parameter 'limitz.x'"),
    (lambda t: t.replace("m2: 5.756", "m2: -5.756"), "node 'plant': mechanism.m2: must be > 0, got -5.756"),
])
def test_a_runs_check_refuses_every_key_no_node_declares(tmp_path, edit, message):
    """A run's check (the launcher's pre-flight, the plain loop, a study) reads every key of every file against
    every node of the graph's table; a library's loader reads only its own keys, so a key it does not know is no
    concern of it (the run's check has refused the file before any node starts)."""
    from pm5dof_loop.graph import load_config

    path = write(tmp_path, edit(MECHANISM))
    with pytest.raises(ConfigError, match=message) as error:
        load_config([path], require={})
    assert str(path) in str(error.value)
    if "m4" in message:
        assert Mechanism.from_config(path).parameters == Mechanism.from_config().parameters


@pytest.mark.slow
def test_loading_the_mechanism_loads_no_other_part_of_the_workbench():
    """The model's loader reads its own parameters: it imports neither the graph's table nor the packages above
    the model (the laws, the estimators, the signals, the view, the bag)."""
    import subprocess
    import sys

    code = ("import sys\nfrom pm5dof_plant import Mechanism\nMechanism.from_config()\n"
            "print(sorted({m.split('.')[0] for m in sys.modules if m.startswith('pm5dof_')}))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "['pm5dof_graph', 'pm5dof_plant']"


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match=re.escape(str(tmp_path / "nope.yaml")) + ": cannot read"):
        load_mechanism(tmp_path / "nope.yaml")


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ConfigError, match="unknown signal 'circle'; the signals are: .*control"):
        load_signal("circle")
    with pytest.raises(ConfigError, match="unknown scenario 'case3'; the scenarios are: .*case1"):
        load_scenario("case3")


def test_bad_control_config(tmp_path):
    text = (Path(config_dir()) / "control.yaml").read_text()
    path = write(tmp_path, text.replace("controller: computed_torque", "controller: lqr"), "control.yaml")
    with pytest.raises(ConfigError,
                       match="control.yaml: node 'controller': controller: unknown control law 'lqr'; the "
                             "registered ones are: computed_torque, feedforward, pd"):
        load_control([*default_files()[:2], path])


def _pocket_waypoints():
    return (config_dir() / "signals" / "pocket.csv").read_text()


def test_a_tool_path_file_is_a_signal_as_it_is(tmp_path, monkeypatch):
    """``--signal hexagon.csv`` (or a YAML file of waypoints): the tool path itself, kind tool_path, named by the
    file, timed at the kind's feed or the run's; a missing one is named."""
    import yaml

    from pm5dof_graph.params import named
    from pm5dof_loop.choices import RunChoices
    from pm5dof_loop.run import RunConfig
    from pm5dof_trajectory.tool_path import ToolPathSignal, read_waypoints

    FEED = named(ToolPathSignal.parameters, "feed")

    paths = tmp_path / "paths"
    paths.mkdir()
    (paths / "hexagon.csv").write_text(_pocket_waypoints())
    rows = read_waypoints(paths / "hexagon.csv")
    (paths / "contour.yaml").write_text(yaml.safe_dump({"waypoints": [
        dict(zip(("x", "y", "z", "alpha", "beta"), map(float, row.pose), strict=True))
        for row in rows]}))
    monkeypatch.chdir(tmp_path)
    signals = {}
    for name, feed in (("paths/hexagon.csv", None), ("paths/contour.yaml", None), ("paths/hexagon.csv", 0.01)):
        config = RunConfig.of_scenario("pocket", choices=RunChoices(signal=name, feed=feed, duration=1.0))
        signals[name, feed] = signal = config.signal
        assert isinstance(signal, ToolPathSignal) and signal.path == (tmp_path / name).resolve()
        assert signal.name == Path(name).stem and signal.feed == (feed or FEED.default)  # the kind's default
    slow = signals["paths/hexagon.csv", 0.01]
    assert signals["paths/contour.yaml", None].duration == pytest.approx(signals["paths/hexagon.csv", None].duration)
    assert slow.duration > 1.9 * signals["paths/hexagon.csv", None].duration  # half the feed, twice as long
    with pytest.raises(ConfigError, match="signal 'paths/none.csv': no such file"):
        RunConfig.of_scenario("pocket", choices=RunChoices(signal="paths/none.csv"))


def test_a_relative_tool_path_is_looked_for_beside_the_file_that_names_it(tmp_path, monkeypatch):
    import yaml

    from pm5dof_loop.choices import RunChoices
    from pm5dof_loop.run import RunConfig

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "hexagon.csv").write_text(_pocket_waypoints())
    (mine / "my_path.yaml").write_text(yaml.safe_dump({"/**": {"ros__parameters": {"signal": {
        "name": "mine", "kind": "tool_path", "path": "hexagon.csv", "feed": 0.04}}}}))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # not where the path file is
    signal = RunConfig.of_scenario("pocket", choices=RunChoices(signal=str(mine / "my_path.yaml"))).signal
    assert signal.path == (mine / "hexagon.csv").resolve() and (signal.name, signal.feed) == ("mine", 0.04)


def test_a_tool_path_is_looked_for_in_config_signals_then_beside_the_user_and_a_missing_one_named_there(
        tmp_path, monkeypatch):
    from pm5dof_trajectory.tool_path import resolve

    monkeypatch.chdir(tmp_path)
    shipped = next(path for path in (config_dir() / "signals").iterdir() if path.suffix == ".csv")
    (tmp_path / shipped.name).write_text("x, y, z, alpha, beta\n")  # the same name beside the user: not taken
    assert resolve(shipped.name) == config_dir() / "signals" / shipped.name
    (tmp_path / "mine.csv").write_text("x, y, z, alpha, beta\n")
    assert resolve("mine.csv") == tmp_path / "mine.csv"
    assert resolve("nowhere/missing.csv") == config_dir() / "signals" / "nowhere" / "missing.csv"
    assert resolve(str(tmp_path / "absent.csv")) == tmp_path / "absent.csv"  # absolute: as given


def test_a_speed_option_for_another_kind_of_signal_is_refused_naming_the_kind():
    from argparse import Namespace

    from pm5dof_bringup.launch import speed_refused
    from pm5dof_plant.scenario import run_files

    with pytest.raises(ConfigError, match="--feed sets a tool path's feed; this run's signal is a sinusoid"):
        speed_refused(Namespace(omega=None, feed=0.1), run_files("case2"))
    with pytest.raises(ConfigError, match="--omega sets a sinusoid's frequency; this run's signal is a tool_path"):
        speed_refused(Namespace(omega=3.0, feed=None), run_files("pocket"))
    speed_refused(Namespace(omega=None, feed=0.1), run_files("pocket"))  # a tool path's own: no refusal


def test_one_off_values_go_as_a_params_file_would_and_are_checked_as_one():
    """``-p [NODE:]NAME:=VALUE``: a node's section or every node's, the value read as YAML, the name checked against
    what the node declares (the nearest named), nested as a params file nests it and merged with the other options;
    a value of the wrong type is refused by the run's check naming the options."""
    import argparse
    from argparse import Namespace

    from pm5dof_bringup.launch import launcher_sections, one_value
    from pm5dof_loop.choices import RunChoices
    from pm5dof_loop.run import RunConfig

    assert one_value("controller:kp:=15000.0") == ("controller", "kp", 15000.0)
    assert one_value("mechanism.m3:=18.0") == ("", "mechanism.m3", 18.0)
    assert one_value("controller:controller:=pd") == ("controller", "controller", "pd")
    for text, message in (("controller:kpp:=1", "node 'controller' declares no parameter 'kpp'; did you mean 'kp'?"),
                          ("robot:kp:=1", "no node 'robot' in the graph"), ("kp=1", "write [NODE:]NAME:=VALUE"),
                          ("mechanism.m33:=1.0",
                           "declares no parameter 'mechanism.m33'; did you mean 'mechanism.m3'?")):
        with pytest.raises(argparse.ArgumentTypeError, match=re.escape(message)):
            one_value(text)
    args = Namespace(view_host=None, view_port=None, view_allow_set=False, view_tls_cert=None, view_tls_key=None,
                     no_scene=False,
                     values=[one_value("mechanism.m3:=18.0"), one_value("controller:kp:=15000.0"),
                             one_value("trajectory:signal.omega:=3.0")])
    sections = RunChoices(controller="pd", omega=2.0, duration=0.5).sections(extra=launcher_sections(args))
    assert sections["/**/trajectory"]["ros__parameters"]["signal"] == {"omega": 3.0}  # -p after --omega: wins
    config = RunConfig.of_scenario("case2", [sections])
    assert config.mechanism("plant").parameters.m3 == 18.0 and config.node("controller")["kp"] == 15000.0
    assert config.control.controller == "pd" and config.signal.omega == 3.0
    wrong = Namespace(view_host=None, view_port=None, view_allow_set=False, view_tls_cert=None, view_tls_key=None,
                     no_scene=False,
                      values=[one_value("controller:kp:=abc")])
    with pytest.raises(ConfigError, match="node 'controller': kp: expected a number, got 'abc'"):
        RunConfig.of_scenario("case2", [RunChoices().sections(extra=launcher_sections(wrong))])


def test_the_run_header_names_each_plug_in_parameter_that_differs_from_its_default():
    from pm5dof_bringup.launch import changed_plugin_parameters
    from pm5dof_loop.run import RunConfig

    assert changed_plugin_parameters(RunConfig.of_scenario("case2").values) == []
    pocket = changed_plugin_parameters(RunConfig.of_scenario("pocket").values)
    assert ("trajectory", "signal.feed", 0.05) in pocket  # config/signals/pocket.yaml's, the kind's is 0.02


def test_a_default_the_config_files_state_is_the_declared_one():
    """One source of truth: a parameter with a declared default that ``config/`` also sets has the same value in
    both (the files are what a run reads; the declaration is what a params file that leaves the key out gets, and
    what the run header compares plug-in values against). Every node's parameters, each file's section for it."""
    from pm5dof_graph.params import REQUIRED, merge, section_applies
    from pm5dof_loop.graph import GRAPH

    merged = merge(default_files())
    compared = 0
    for row in GRAPH.rows:
        stated = {}
        for section, entries in merged.items():
            if section_applies(section, row.name):
                stated.update(entries)
        for param in GRAPH.parameters(row.name):
            if param.default is REQUIRED or param.name not in stated:
                continue
            value, source = stated[param.name]
            default = list(param.default) if isinstance(param.default, tuple) else param.default
            assert value == default and type(value) is type(default), (row.name, param.name, value, default, source)
            compared += 1
    assert compared >= 17  # the sensors and drives, the scene, the live view
