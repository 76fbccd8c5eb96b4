"""The structure the packages promise: what imports what, one configuration, namespaces, per-instance model
workspaces, bags read by their own schemas, experiments that never reuse a run that is not the same run."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest
import yaml

from graph_helpers import finish, free_domain, launch, progress_lines, start
from pm5dof_bag.reader import read_run

ROOT = Path(__file__).resolve().parents[2]


# ----------------------------------------------------------------------------- imports
@pytest.mark.slow
def test_the_bag_and_graph_packages_and_the_fk_node_import_neither_casadi_nor_torch():
    code = ("import sys\n"
            "import pm5dof_bag, pm5dof_bag.reader, pm5dof_bag.metrics, pm5dof_bag.analyze, pm5dof_bag.recover\n"
            "import pm5dof_graph, pm5dof_graph.topics, pm5dof_graph.codec, pm5dof_graph.params, pm5dof_graph.status\n"
            "import pm5dof_graph.domains, pm5dof_graph.nodes, pm5dof_graph.lines, pm5dof_graph.scheduling\n"
            "light = sorted(m for m in ('casadi', 'torch', 'rclpy') if m in sys.modules)\n"
            "import pm5dof_fk.node\n"
            "print(light, 'torch' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split("\n")[0] == "[] False"  # not even rclpy for the bag and the pure graph modules


# The layers of the house: each package and the first-party packages its modules may import (at module level or
# inside a function). A package not listed below another is never imported by it: the libraries never reach up
# to the apps (bringup, study), and node-side code never to the supervisor.
LAYERS = {
    "pm5dof_graph": set(),
    "pm5dof_plant": {"pm5dof_graph"},
    "pm5dof_fk": {"pm5dof_graph", "pm5dof_plant"},
    "pm5dof_trajectory": {"pm5dof_graph", "pm5dof_plant"},
    "pm5dof_control": {"pm5dof_graph", "pm5dof_plant"},  # its interface and the model, as a ros2_control controller
    # the run assembled above its packages: the graph's table (who implements each node), the plain loop
    "pm5dof_loop": {"pm5dof_graph", "pm5dof_plant", "pm5dof_fk", "pm5dof_trajectory", "pm5dof_control",
                    "pm5dof_bag", "pm5dof_view"},
    "pm5dof_bag": {"pm5dof_graph"},
    "pm5dof_mujoco": {"pm5dof_graph", "pm5dof_plant", "pm5dof_fk", "pm5dof_trajectory", "pm5dof_control"},
    "pm5dof_fk_training": {"pm5dof_graph", "pm5dof_plant", "pm5dof_fk"},
    # identification: the model's regressor, the excitation signal, the bags it reads
    "pm5dof_ident": {"pm5dof_graph", "pm5dof_plant", "pm5dof_trajectory", "pm5dof_bag"},
    "pm5dof_study": {"pm5dof_graph", "pm5dof_plant", "pm5dof_fk", "pm5dof_trajectory", "pm5dof_control",
                     "pm5dof_loop", "pm5dof_bag", "pm5dof_ident"},
    "pm5dof_view": {"pm5dof_graph", "pm5dof_plant", "pm5dof_trajectory", "pm5dof_bag"},
    "pm5dof_bringup": {"pm5dof_graph", "pm5dof_plant", "pm5dof_fk", "pm5dof_trajectory", "pm5dof_control",
                       "pm5dof_loop", "pm5dof_bag", "pm5dof_mujoco", "pm5dof_view", "pm5dof_ident"},
}


MODULE_REFERENCE = __import__("re").compile(r"\b(pm5dof_\w+(?:\.\w+)*):\w+")


def first_party_imports() -> dict[str, set[str]]:
    """Each module of src/ (dotted name) and the first-party modules it imports anywhere in its text."""
    import ast

    modules = {}
    for path in sorted((ROOT / "src").glob("pm5dof_*/pm5dof_*/**/*.py")):
        relative = path.relative_to(ROOT / "src").parts[1:]
        name = ".".join(relative)[:-3].removesuffix(".__init__")
        modules[name] = path
    imports = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1]
                                    + ([node.module] if node.module else []))
                targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                           for alias in node.names]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                # a module named in a string and imported by it later (a table's "module:attribute", an entry
                # point): an import as much as one written out
                targets = [match.group(1) for match in MODULE_REFERENCE.finditer(node.value)]
            found |= {target for target in targets if target.split(".")[0] in LAYERS}
        imports[name] = {target if target in modules else target.rsplit(".", 1)[0] for target in found} - {name}
    return imports


def test_the_packages_import_only_the_layers_below_them_and_no_module_imports_itself_back():
    """The house's rules, read from the code's own imports: every package imports only those LAYERS allows, and
    no chain of imports between modules leads back to where it started (no import cycle, lazy imports too)."""
    imports = first_party_imports()
    assert len(imports) > 60  # the reading found the house
    assert "pm5dof_plant.node" in imports["pm5dof_loop.graph"]  # and the modules a table names in its strings
    reaching = sorted(f"{module} imports {target}" for module, targets in imports.items() for target in targets
                      if target.split(".")[0] != module.split(".")[0]
                      and target.split(".")[0] not in LAYERS[module.split(".")[0]])
    assert not reaching, reaching
    state: dict[str, int] = {}

    def visit(module, path):  # depth first: a module met again on the current path closes a cycle
        state[module] = 1
        for target in sorted(imports.get(module, ())):
            assert state.get(target) != 1, "import cycle: " + " -> ".join([*path, module, target])
            if target not in state:
                visit(target, [*path, module])
        state[module] = 2

    for module in sorted(imports):
        if module not in state:
            visit(module, [])


# ----------------------------------------------------------------------------- model workspaces
def test_two_plants_in_one_process_give_what_each_gives_alone():
    """pinocchio's model/data split: each Plant and Mechanism has buffers of its own, so two stepped in turn give
    bit for bit what each gives alone (with one shared workspace the second's state leaked into the first)."""
    from pm5dof_plant import Mechanism, Plant, load_plant

    friction, _, integrator = load_plant()
    mechanism = Mechanism.from_config()
    starts = ([0.0, 0.1, -0.55, 0.0, 0.0], [0.05, -0.04, -0.7, 0.1, -0.08])
    force = mechanism.holding_forces(starts[0]) + 40.0

    def run(plants, steps=200):
        trace = {id(p): [] for p in plants}
        for _ in range(steps):
            for plant in plants:
                plant.step(force, np.array([30.0, -20.0, 10.0, 0.0, 0.0]))
                trace[id(plant)].append(np.concatenate([plant.q, plant.qd, plant.measure()[0]]))
        return [np.array(trace[id(p)]) for p in plants]

    alone = [run([Plant(Mechanism.from_config(), integrator, friction, q0)])[0] for q0 in starts]
    together = run([Plant(Mechanism.from_config(), integrator, friction, q0) for q0 in starts])
    assert not np.array_equal(alone[0], alone[1])
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a, b)


# ----------------------------------------------------------------------------- bags by their own schema
def test_the_reader_decodes_every_topic_by_the_bags_own_schema(tmp_path):
    """A topic of a type the graph does not publish is read, not skipped: std_msgs/msg/String (the codec, from
    the schema text) and a type with a sequence (mcap_ros2's decoder), both written by mcap_ros2's own writer."""
    from mcap_ros2.writer import Writer

    path = tmp_path / "other.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        text = writer.register_msgdef("std_msgs/msg/String", "string data")
        pairs = writer.register_msgdef("test_msgs/msg/Samples",
                                       "# a sequence: not in the codec\nint32[] values\nstring name")
        for k in range(3):
            writer.write_message("/chatter", text, {"data": f"hello {k}"}, log_time=k, publish_time=k)
            writer.write_message("/samples", pairs, {"values": list(range(k + 1)), "name": f"s{k}"}, log_time=k,
                                 publish_time=k)
        writer.finish()
    run = read_run(path)
    assert run["/chatter"].fields["data"].tolist() == ["hello 0", "hello 1", "hello 2"]
    assert [list(v) for v in run["/samples"].fields["values"]] == [[0], [0, 1], [0, 1, 2]]
    assert run["/samples"].fields["name"].tolist() == ["s0", "s1", "s2"]


# ----------------------------------------------------------------------------- one configuration
def params_file(path: Path, sections: dict) -> Path:
    path.write_text(yaml.safe_dump({section: {"ros__parameters": values} for section, values in sections.items()}))
    return path


def logged_parameters(log: Path, node: str) -> dict:
    for line in log.read_text().splitlines():
        if line.startswith(f"{node}: parameters "):
            return json.loads(line[len(f"{node}: parameters "):])
    raise AssertionError(f"{log} has no parameters line of {node}")


@pytest.mark.ros
def test_a_params_file_reaches_the_plant_the_controller_the_trajectory_and_the_preflight_alike(tmp_path):
    """One file changes friction, the force limit and the sample period: every node that declares them reports
    the file's values, run.json records them, the pre-flight check used them, and the plant steps at 2 ms."""
    changes = params_file(tmp_path / "changes.yaml", {"/**": {
        "friction": {"coulomb": 45.0}, "integrator": {"force_limit": 18000.0, "sample_period": 0.002}}})
    out = tmp_path / "run"
    process = launch(out, "--controller", "pd", "--duration", "1", "--params-file", str(changes))
    assert process.returncode == 0, process.stdout + process.stderr
    assert "force limit 18000 N, sample period 0.002 s" in process.stderr
    expected = {"friction.coulomb": 45.0, "integrator.force_limit": 18000.0, "integrator.sample_period": 0.002}
    recorded = json.loads((out / "run.json").read_text())["parameters"]
    for node in ("plant", "controller", "trajectory", "fk"):
        logged = logged_parameters(out / "logs" / f"{node}.log", node)
        assert {key: logged[key] for key in expected} == expected, node
        assert {key: recorded[node][key] for key in expected} == expected, node
    run = read_run(out / "bag")
    assert run.custom_data["parameters"]["plant"]["friction.coulomb"] == 45.0
    shown = subprocess.run([sys.executable, "-m", "pm5dof_bag.analyze", str(out)], capture_output=True, text=True)
    assert "  friction: coulomb=45.0" in shown.stdout and "force_limit=18000.0" in shown.stdout, shown.stdout
    stamps = np.sort(run["/pm5dof/truth"].stamps)
    assert len(stamps) == 500 and np.array_equal(stamps, np.arange(500) * 2_000_000)


@pytest.mark.parametrize("sections, message", [
    ({"/**": {"integrator": {"force_limit": 100.0}}}, r"needs .* N on leg \d just to follow it, beyond the force "
                                                      r"limit of 100 N"),
    ({"/**": {"friction": {"coulmb": 30.0}}}, r"changes.yaml: /\*\*: unknown parameter 'friction.coulmb'; did you "
                                              r"mean 'friction.coulomb'\?"),
    ({"/**/controller": {"kp": "fast"}}, r"changes.yaml: node 'controller': kp: expected a number, got 'fast'"),
    ({"/**": {"mechanism": {"m3": -15.0}}}, r"changes.yaml: node '\w+': mechanism.m3: must be > 0, got -15.0"),
    ({"/**/planet": {"duration": 1.0}}, r"changes.yaml: section '/\*\*/planet' matches no node"),
])
@pytest.mark.slow
def test_a_bad_params_file_is_refused_before_any_node_starts_naming_file_node_and_key(tmp_path, sections, message):
    import re

    changes = params_file(tmp_path / "changes.yaml", sections)
    process = launch(tmp_path / "run", "--duration", "1", "--params-file", str(changes))
    assert process.returncode == 2, process.stdout + process.stderr
    assert "will not run" in process.stderr and re.search(message, process.stderr), process.stderr
    assert not (tmp_path / "run").exists()  # nothing started, nothing written


@pytest.mark.slow
def test_a_params_file_with_a_yaml_syntax_error_is_named_with_its_line(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("/**:\n  ros__parameters:\n    friction: [\n")
    process = launch(tmp_path / "run", "--duration", "1", "--params-file", str(broken))
    assert process.returncode == 2
    assert f"{broken}: not valid YAML at line" in process.stderr


# ----------------------------------------------------------------------------- namespaces
@pytest.mark.ros
def test_a_second_graph_in_another_namespace_runs_beside_the_first_in_one_domain(tmp_path):
    """Two runs in one ROS domain, /pm5dof and /cell2: neither hears the other (each bag exact, each controller
    its own), and the second's bag records its topics under /cell2."""
    domain = free_domain()
    runs = {"a": ("/pm5dof", "pd"), "b": ("/cell2", "computed_torque")}
    processes = {name: start(tmp_path / name, "--namespace", namespace, "--controller", controller, "--duration", "1",
                             domain=domain) for name, (namespace, controller) in runs.items()}
    for process in processes.values():
        output, _ = finish(process, 240)
        assert process.returncode == 0, output
    for name, (namespace, controller) in runs.items():
        run = read_run(tmp_path / name / "bag")
        assert not run.partial, run.problems
        assert run.namespace == namespace and f"{namespace}/truth" in run.topics
        for topic in ("truth", "command", "leg_state", "estimate", "reference", "plant_input"):
            samples = np.sort(run.by_name(topic).fields["sample"])
            assert np.array_equal(samples, np.arange(1000)), (name, topic)
        assert set(run.by_name("command").fields["controller"]) == {controller}
        assert run.custom_data["ros_domain_id"] == domain


# ----------------------------------------------------------------------------- experiments' reuse
@pytest.mark.ros
def test_experiments_rerun_a_killed_run_and_reuse_only_the_same_complete_one(tmp_path, monkeypatch):
    from pm5dof_bringup import experiments

    arguments = ("--controller", "pd", "--duration", "6")
    out = tmp_path / "killed"
    process = start(out, *arguments, "--composed", domain=free_domain())
    progress_lines(out, process, 1, log="graph.log")  # the composed graph's one log
    process.send_signal(signal.SIGINT)
    finish(process, 120)
    recorded = json.loads((out / "run.json").read_text())
    monkeypatch.setattr(experiments, "git_commit", lambda: recorded["git_commit"].removesuffix("-dirty"))
    recorded["git_commit"] = recorded["git_commit"].removesuffix("-dirty")  # as if recorded on a clean tree
    (out / "run.json").write_text(json.dumps(recorded))
    wanted = [*arguments, "--composed"]
    assert "incomplete" in experiments.reuse_problem(out, wanted)
    rerun = experiments.run(out, Namespace(separate=False), *arguments)  # the killed run is replaced
    assert not rerun.partial and len(rerun.by_name("truth")) == 6000
    again = json.loads((out / "run.json").read_text())
    again["git_commit"] = again["git_commit"].removesuffix("-dirty")  # (the tests run on a clean tree in CI)
    (out / "run.json").write_text(json.dumps(again))
    monkeypatch.setattr(experiments, "git_commit", lambda: again["git_commit"])
    assert experiments.reuse_problem(out, wanted) is None
    assert "arguments" in experiments.reuse_problem(out, ["--controller", "pd", "--duration", "7", "--composed"])
    monkeypatch.setattr(experiments, "git_commit", lambda: "0" * 40)
    assert "commit" in experiments.reuse_problem(out, wanted)
