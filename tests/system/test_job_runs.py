"""Jobs sent to a running machine over real processes: a run of ``--signal hold`` and ``scripts/pm5dof-job`` as a
user types it. A refused job (its reason, the machine not disturbed), two jobs at once (the second queued behind
the first), a canceled one (at rest on its path); then the bag: every job's events with its program, and every
reference of every job's samples equal, to the bit, to the job planned again from the program the bag holds."""
import subprocess
import time

import numpy as np
import pytest

from graph_helpers import ROOT, finish, free_domain, start
from pm5dof_bag.reader import read_run
from pm5dof_loop.run import RunConfig

pytestmark = [pytest.mark.slow, pytest.mark.ros]

FIRST = "(a 40 mm line)\nG21 G90\nG1 X40 Y0 Z-600 F3000\nM30\n"
SECOND = "G21 G90\nG1 X40 Y30 Z-600 F3000\nG1 X0 F3000\nM30\n"
SLOW = "G21 G90\nG1 X0 Y-40 Z-600 F600 (40 mm at 10 mm/s)\nM30\n"
FAR = "G21 G90\nG0 X0 Y0 Z-600\nG1 X200 F600\nM30\n"


def job_command(*arguments: str, timeout: float = 120.0) -> subprocess.Popen:
    return subprocess.Popen([str(ROOT / "scripts" / "pm5dof-job"), "send", *arguments], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for_run(out, process, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not (out / "logs" / "plant.log").exists() or "t=1.000 s" not in (out / "logs" / "plant.log").read_text():
        assert process.poll() is None, process.stdout.read()
        assert time.monotonic() < deadline, "the hold run did not reach 1 s"
        time.sleep(0.2)


def test_jobs_are_queued_refused_and_canceled_and_every_one_is_in_the_bag(tmp_path):
    programs = {}
    for name, text in (("first", FIRST), ("second", SECOND), ("slow", SLOW), ("far", FAR)):
        programs[name] = tmp_path / f"{name}.ngc"
        programs[name].write_text(text)
    out = tmp_path / "run"
    # 40 s: a job still running when the run ends is aborted, and the four clients' start-ups and the two jobs
    # before the slow one once took 15.4 s of the run here (a run of 16 s aborted the slow job's stop)
    run = start(out, "--signal", "hold", "--scenario", "pocket", "--duration", "40", domain=free_domain())
    try:
        wait_for_run(out, run)
        far = job_command(str(programs["far"]), "--run", str(out))
        _, errors = finish(far, 120)
        assert far.returncode == 2, errors
        assert "job far: refused: job 'far': part program" in errors and "far.ngc, line 3 of far.ngc: x = 0.2 " \
            "outside [-0.15, 0.15] (config limits.x)" in errors
        first = job_command(str(programs["first"]), "--run", str(out), "--every", "0")
        time.sleep(0.3)
        second = job_command(str(programs["second"]), "--run", str(out), "--set", "acceleration=2.0")
        first_out, first_errors = finish(first, 120)
        second_out, second_errors = finish(second, 120)
        assert first.returncode == 0 and second.returncode == 0, (first_errors, second_errors)
        assert "job first: completed: completed in" in first_out and "% of its cycle" in first_out
        assert "line 3 of first.ngc" in first_out  # the progress names the move by the program's own line
        slow = job_command(str(programs["slow"]), "--run", str(out), "--cancel-after", "1.5")
        slow_out, slow_errors = finish(slow, 120)
        assert slow.returncode == 1, slow_errors
        assert "job slow: canceling" in slow_out and "job slow: canceled: canceled at t = " in slow_out
        assert "at rest on its path" in slow_out and "s planned, ran " in slow_out
        output, _ = finish(run, 240)
        assert run.returncode == 0, output
    finally:
        if run.poll() is None:
            run.terminate()
            finish(run, 60)

    bag = read_run(out / "bag")
    events = bag["/pm5dof/jobs"]
    said = [(events.fields["job"][i], events.fields["event"][i]) for i in range(len(events))]
    assert sorted(said) == sorted([("far", "refused"), ("first", "queued"), ("first", "started"),
                                   ("first", "completed"), ("second", "queued"), ("second", "started"),
                                   ("second", "completed"), ("slow", "queued"), ("slow", "started"),
                                   ("slow", "stopping"), ("slow", "canceled")])
    index = {(events.fields["job"][i], events.fields["event"][i]): i for i in range(len(events))}
    assert events.fields["program"][index["first", "queued"]] == FIRST
    assert events.fields["program"][index["second", "queued"]] == SECOND
    start_of = {name: int(events.fields["sample"][index[name, "started"]]) for name in ("first", "second", "slow")}
    end_of = {name: int(events.fields["sample"][index[name, event]]) for name, event in
              (("first", "completed"), ("second", "completed"), ("slow", "canceled"))}
    # the two sent at once ran one after the other: the later queued while the earlier ran, started after its end
    # (at the first sample not yet published when it came: the references go out up to 2 s ahead), the machine
    # held at rest where the earlier left it in between
    earlier, later = sorted(("first", "second"), key=start_of.get)
    assert said.index((later, "queued")) < said.index((earlier, "completed"))
    assert start_of[later] >= end_of[earlier]
    # every reference of the run, replayed from the jobs' events the bag holds (the canceled job's stop too): the
    # same to the bit
    from pm5dof_trajectory.jobs import JobReplay

    reference = bag["/pm5dof/reference"]
    samples = np.asarray(reference.fields["sample"])
    poses = np.asarray(reference.fields["q"])
    values = RunConfig.of_scenario("pocket").values["trajectory"]
    replay = JobReplay(poses[0], values, 0.001, tmp_path / "replay")
    for i in range(len(events)):
        replay.apply({name: events.fields[name][i] for name in events.fields})
    assert len(replay.started) == 3
    replayed, replayed_rates, _ = replay.evaluate_many(samples * 0.001)
    assert np.array_equal(replayed, poses) and np.array_equal(replayed_rates, np.asarray(reference.fields["qd"]))
    for name in ("first", "second"):
        number = int(events.fields["number"][index[name, "started"]])
        plan = replay.started[replay.numbers.index(number)][1]
        assert plan.duration == pytest.approx((end_of[name] - start_of[name]) * 0.001, abs=1.5e-3)
    # the scene drew each job's path ahead from the same events: a frame in the middle of the earlier job
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    scene = read_run(out / "bag", keep_raw=True)["/pm5dof/scene"]
    middle = (start_of[earlier] + end_of[earlier]) // 2
    frame = int(np.argmin(np.abs(np.asarray(scene.stamps) - middle * 1_000_000)))
    markers = deserialize_message(bytes(scene.raw[frame]), MarkerArray).markers
    ahead = np.array([(p.x, p.y, p.z) for p in next(m for m in markers if m.ns == "path_ahead").points])
    t = int(scene.stamps[frame]) / 1e9
    assert ahead.shape[0] > 2 and np.ptp(ahead, axis=0).max() > 1e-3  # it moves: the job's path, not the hold
    on_path, _, _ = replay.evaluate_many(np.linspace(t, t + (len(ahead) - 1) * (ahead_span(len(ahead))), len(ahead)))
    assert np.allclose(ahead, on_path[:, :3], rtol=0, atol=1e-12)
    between = (samples > end_of[earlier]) & (samples < start_of[later])
    assert np.all(poses[between] == poses[between][:1])  # (none when it came before the end's reference was
    assert not np.any(np.asarray(reference.fields["qd"])[between])  # published)
    # the canceled job: at rest on its path (the line from where it started towards y = -40 mm) from its stop on
    stop = end_of["slow"]
    held = poses[samples >= stop]
    assert np.all(np.abs(held - held[0]) < 1e-12) and -0.04 < held[0][1] < poses[samples == start_of["slow"]][0][1]
    assert np.max(np.abs(np.asarray(reference.fields["qd"])[samples >= stop])) < 1e-9


def ahead_span(points: int) -> float:
    """The time between the path ahead's points: the scene's ``ahead`` seconds over ``path_points`` points
    (config/view.yaml)."""
    from pm5dof_graph.params import config_dir, load_values
    from pm5dof_view.node_parameters import PARAMETERS

    values = load_values(PARAMETERS, [config_dir() / "view.yaml", config_dir() / "mechanism.yaml",
                                      config_dir() / "plant.yaml"], node="scene")
    assert values["path_points"] == points
    return values["ahead"] / (points - 1)
