"""Every reader of a file a user hands over, walked over a corpus of damaged files (``tests/damaged.py``): binary
bytes, the file cut mid-way, empty, UTF-16 or Latin-1, a directory in its place, words where numbers go.

Each gets the reader's own error in one line naming the file and what is wrong (the unit tier, in this process),
and each command that reads it exits 2 with that line, no traceback and nothing written (the slow tier). A bag cut
mid-way is the one by design read in part: a killed recorder's bag holds the run up to its last chunk, and the
analysis says so in a warning naming the file.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import damaged
import pytest

ROOT = Path(__file__).resolve().parents[2]
PYTHON = sys.executable


def good_bag(folder: Path) -> Path:
    from bag.test_analysis import make_bag

    return make_bag(folder / "good_bag")


def bag_folder(path: Path, folder: Path) -> Path:
    """A bag folder whose metadata.yaml is ``path`` (damaged) beside a good MCAP file."""
    bag = folder / "bag"
    bag.mkdir(parents=True, exist_ok=True)
    good = good_bag(folder / "source")
    shutil.copy(good / "good_bag_0.mcap", bag / "bag_0.mcap")
    shutil.move(str(path), bag / "metadata.yaml")
    return bag


def fk_params(path: Path, folder: Path) -> Path:
    params = folder / "fk.yaml"
    params.write_text(f"/**/fk:\n  ros__parameters:\n    model: {path}\n")
    return params


def study_folder(name: str):
    def wrap(path: Path, folder: Path) -> Path:
        study = folder / "study"
        study.mkdir()
        (study / "summary.json").write_text(json.dumps(SUMMARY))
        (study / "points.csv").write_text(POINTS)
        (study / name).unlink()
        shutil.move(str(path), study / name)
        return study
    return wrap


def run_folder(path: Path, folder: Path) -> Path:
    run = folder / "run"
    run.mkdir()
    shutil.move(str(path), run / "run.json")
    return run


SUMMARY = {"name": "s", "points": 1, "done": 1, "failed": 0, "groups": [], "by": []}
POINTS = "id,status,controller,case,omega,seed,kp,kv,mismatch,fk,hardware,rms,error\n" \
         "p1,done,pd,case2,6.28,1,20000.0,400.0,none,dnn,ideal,0.01,\n"


def params_reader(path):
    """A run's check of its files, config/'s and this one after them (as --params-file adds it)."""
    from pm5dof_loop.graph import load_config
    from pm5dof_plant.scenario import run_files

    load_config([*run_files("case2"), path])


def tool_path_reader(path):
    from pm5dof_trajectory.tool_path import read_waypoints

    read_waypoints(Path(path))


def signal_reader(path):
    from pm5dof_loop.graph import load_config
    from pm5dof_plant.scenario import run_files, signal_files

    load_config([*run_files("case2"), *signal_files(str(path))])


def study_reader(path):
    from pm5dof_study.spec import load_study

    load_study(path)


def bag_reader(path):
    from pm5dof_bag.streaming import summarise

    return summarise(path)


def model_reader(path):
    from pm5dof_fk.model_file import load_model

    load_model(path)


def study_folder_reader(path):
    from pm5dof_study.results import study_text

    study_text(path)


def run_reader(path):
    from pm5dof_bringup.param import run_address

    run_address(path)


def errors():
    from pm5dof_bag.reader import BagError
    from pm5dof_bringup.param import ParamError
    from pm5dof_fk.model_file import ModelFileError
    from pm5dof_graph.params import ConfigError
    from pm5dof_study.results import StudyFolderError
    from pm5dof_study.spec import SpecError
    from pm5dof_trajectory.tool_path import ToolPathError

    return (BagError, ParamError, ModelFileError, ConfigError, StudyFolderError, SpecError, ToolPathError)


@dataclass
class Reader:
    """A file a user hands over: its name, a good one, the same with words where numbers go, how a test hands it
    to the library (``read``) and to its command (``command(path, out)``, ``out``: where the command would write),
    and, for a file read inside a folder, how the folder is made around it (``wrap``)."""

    file_name: str
    good: Callable[[Path], bytes]
    words: bytes
    read: Callable
    command: Callable[[str, str], list]
    wrap: Callable | None = None
    command_wrap: Callable | None = None  # how the command is handed the file (the FK model: in a params file)


def model_path() -> Path:
    from pm5dof_fk.model_file import DEFAULT_MODEL

    return DEFAULT_MODEL


LAUNCH = [PYTHON, "-m", "pm5dof_bringup.launch", "--duration", "1"]
READERS = {
    "params file": Reader("p.yaml", lambda _: (ROOT / "config" / "mechanism.yaml").read_bytes(),
                          b"/**/controller:\n  ros__parameters:\n    kp: twenty\n", params_reader,
                          lambda f, o: [*LAUNCH, "--params-file", f, "--out", o]),
    "tool path (CSV)": Reader("t.csv", lambda _: (ROOT / "config" / "signals" / "pocket.csv").read_bytes(),
                              b"x,y,z,alpha,beta\n0.0,0.1,-0.6,0,0\n0.05,one,-0.6,0,0\n", tool_path_reader,
                              lambda f, o: [*LAUNCH, "--signal", f, "--out", o]),
    "tool path (YAML)": Reader("w.yaml", lambda _: b"waypoints:\n  - {x: 0.0, y: 0.1, z: -0.6, alpha: 0, beta: 0}\n"
                                                   b"  - {x: 0.05, y: 0.1, z: -0.6, alpha: 0, beta: 0}\n",
                               b"waypoints:\n  - {x: 0.0, y: one, z: -0.6, alpha: 0, beta: 0}\n", tool_path_reader,
                               lambda f, o: [*LAUNCH, "--signal", f, "--out", o]),
    "signal's params file": Reader("s.yaml", lambda _: (ROOT / "config" / "signals" / "control.yaml").read_bytes(),
                                   b"/**:\n  ros__parameters:\n    signal:\n      omega: fast\n", signal_reader,
                                   lambda f, o: [*LAUNCH, "--signal", f, "--out", o]),
    "study spec": Reader("spec.yaml", lambda _: (ROOT / "studies" / "speed.yaml").read_bytes(),
                         b"study: {duration: five}\ngrid: {seed: [1]}\n", study_reader,
                         lambda f, o: [PYTHON, "-m", "pm5dof_study.cli", f, "--out", o]),
    "bag (MCAP)": Reader("b.mcap", lambda folder: (good_bag(folder) / "good_bag_0.mcap").read_bytes(),
                         b"an MCAP file: 1 2 3\n", bag_reader,
                         lambda f, o: [PYTHON, "-m", "pm5dof_bag.analyze", f, "--json", o]),
    "bag's metadata.yaml": Reader("metadata.yaml", lambda folder: (good_bag(folder) / "metadata.yaml").read_bytes(),
                                  b"rosbag2_bagfile_information:\n  custom_data: [1, 2]\n", bag_reader,
                                  lambda f, o: [PYTHON, "-m", "pm5dof_bag.analyze", f, "--json", o], bag_folder),
    "FK model file": Reader("m.json", lambda _: model_path().read_bytes(),
                            json.dumps({**json.loads(model_path().read_text()), "weights": "many"}).encode(),
                            model_reader, lambda f, o: [*LAUNCH, "--params-file", f, "--out", o],
                            command_wrap=fk_params),
    "study's summary.json": Reader("summary.json", lambda _: json.dumps(SUMMARY).encode(),
                                   json.dumps({**SUMMARY, "points": "one"}).encode(), study_folder_reader,
                                   lambda f, o: [PYTHON, "-m", "pm5dof_study.results", "--study", f],
                                   study_folder("summary.json")),
    "study's points.csv": Reader("points.csv", lambda _: POINTS.encode(),
                                 POINTS.replace(",6.28,", ",fast,").encode(), study_folder_reader,
                                 lambda f, o: [PYTHON, "-m", "pm5dof_study.results", "--study", f],
                                 study_folder("points.csv")),
    "run's run.json": Reader("run.json", lambda _: b'{"ros_domain_id": "5", "namespace": "/pm5dof"}\n',
                             b'{"ros_domain_id": "many", "namespace": "/pm5dof"}\n', run_reader,
                             lambda f, o: [PYTHON, "-m", "pm5dof_bringup.param", "list", "controller", "--run", f],
                             run_folder),
}
# the damages a reader takes by design, and what it says instead of refusing: a bag cut mid-way is read up to its
# last complete chunk (a killed recorder's bag), one with an empty metadata.yaml or one cut mid-way (block YAML cut
# at a line reads as a shorter file) from its MCAP file alone; each marked partial, the problem said
READ_IN_PART = {("bag (MCAP)", "cut"), ("bag's metadata.yaml", "empty"), ("bag's metadata.yaml", "cut")}


def cases():
    for name in READERS:
        for damage in damaged.DAMAGES:
            binary = name == "bag (MCAP)"
            if damage in damaged.TEXT_ONLY and binary:
                continue
            yield pytest.param(name, damage, id=f"{name}-{damage}")


def damaged_file(tmp_path: Path, name: str, damage: str) -> Path:
    reader = READERS[name]
    path = damaged.make(tmp_path / "files", reader.file_name, reader.good(tmp_path / "good"), damage, reader.words)
    return reader.wrap(path, tmp_path / "files") if reader.wrap else path


@pytest.mark.parametrize("name", list(READERS))
def test_every_reader_takes_its_good_file(tmp_path, name):
    """The corpus is meaningful: each reader reads the good file the damages are made from."""
    reader = READERS[name]
    path = tmp_path / "files" / reader.file_name
    path.parent.mkdir(parents=True)
    path.write_bytes(reader.good(tmp_path / "good"))
    reader.read(reader.wrap(path, tmp_path / "files") if reader.wrap else path)


@pytest.mark.parametrize("name, damage", list(cases()))
def test_a_damaged_file_gets_the_readers_own_error_in_one_line_naming_it(tmp_path, name, damage):
    path = damaged_file(tmp_path, name, damage)
    reader = READERS[name]
    if (name, damage) in READ_IN_PART:
        result = reader.read(path)
        assert result["partial"] and result["problems"], result
        return
    with pytest.raises(errors()) as error:
        reader.read(path)
    message = str(error.value)
    assert "\n" not in message, message
    named = {str(path), str(path.parent), *(str(p) for p in Path(path).rglob("*"))} if Path(path).is_dir() \
        else {str(path)}
    assert any(candidate in message for candidate in named), f"{message!r} names none of {named}"
    what = {"binary": ("binary data", "not an MCAP file", "not one message", "bad magic"),
            "utf16": ("UTF-16 text",), "latin1": ("not UTF-8 text (byte 0xe9 at line 1, column 4)",),
            "directory": ("a directory", "no .mcap file in this folder", "is a directory")}.get(damage)
    if what:
        assert any(word in message for word in what), (damage, message)


SLOW_DAMAGES = ("binary", "cut", "latin1", "directory", "words")


@pytest.mark.slow
@pytest.mark.parametrize("name", list(READERS))
def test_each_command_refuses_a_damaged_file_in_one_line_exit_2_writing_nothing(tmp_path, name):
    reader = READERS[name]
    for damage in SLOW_DAMAGES:
        if damage in damaged.TEXT_ONLY and name == "bag (MCAP)":
            continue
        folder = tmp_path / damage
        path = damaged_file(folder, name, damage)
        if reader.command_wrap:
            path = reader.command_wrap(path, folder / "files")
        out = folder / "out"
        result = subprocess.run([str(word) for word in reader.command(str(path), str(out))], capture_output=True,
                                text=True, timeout=300, cwd=ROOT)
        lines = [line for line in result.stderr.splitlines() if line.strip() and not line.startswith("pre-flight")]
        if (name, damage) in READ_IN_PART:
            assert result.returncode == 0 and "was read only in part" in result.stderr, result.stderr
            continue
        assert result.returncode == 2, (damage, result.returncode, result.stderr)
        assert "Traceback" not in result.stderr and len(lines) == 1, (damage, result.stderr)
        assert str(path) in lines[0] or str(path.parent) in lines[0], (damage, lines[0])
        assert not out.exists(), (damage, "wrote", out)
