"""Jobs on a running machine without ROS (``pm5dof_trajectory.jobs``): the queue's order and each job's start, the
reference each makes (its planned path from where the machine is, exactly), a refusal that changes nothing, a
cancel that brings the tool to rest on its path within every limit, the jobs behind a canceled one planned again
from where it stopped, and the errors measured per job."""
import numpy as np
import pytest
from limits_helpers import assert_within

from pm5dof_loop.run import RunConfig
from pm5dof_plant.model import Mechanism
from pm5dof_trajectory.jobs import CANCELED, COMPLETED, QUEUED, REFUSED, RUNNING, JobBook, JobError, JobRequest
from pm5dof_trajectory.path_geometry import distance_to_polyline

MECHANISM = Mechanism.from_config()
HOLD = np.array([0.0, 0.0, -0.6, 0.0, 0.0])
LINE = "G21 G90\nG1 X20 Y0 Z-600 F3000\nM30\n"           # 20 mm along x at 50 mm/s
SLOW = "G21 G90\nG1 X-60 Y0 Z-600 F600\nM30\n"           # 60 mm at 10 mm/s: 6 s


@pytest.fixture
def book(tmp_path):
    values = RunConfig.of_scenario("pocket").values["trajectory"]
    return JobBook(HOLD, values, 0.001, tmp_path / "jobs")


def published(book, start, end, period=0.001):
    """The references the trajectory node would publish from sample ``start`` to ``end``, advancing the book."""
    rows = []
    for k in range(start, end):
        book.advance(k * period)
        rows.append(book.reference(k * period))
    return tuple(np.array([row[i] for row in rows]) for i in range(3))


def test_jobs_run_in_order_each_from_where_the_last_left_the_machine(book):
    first = book.submit(JobRequest("first", LINE.replace("X20", "X40"), "gcode"))
    second = book.submit(JobRequest("second", "G21 G90\nG1 X40 Y20 Z-600 F3000\n", "gcode"))
    assert first.state == second.state == QUEUED and np.allclose(second.start_pose, [0.04, 0, -0.6, 0, 0])
    q, _, _ = published(book, 0, 100)  # the first starts at the first sample not yet published
    assert first.start == 0.0 and book.running is first and first.plan.duration > 0.4
    assert np.array_equal(q[0], HOLD) and np.array_equal(q[-1], first.plan.evaluate(0.099)[0])
    end = int(round(first.end / 0.001))
    published(book, 100, 500)
    q, qd, _ = published(book, 500, end + 5)  # from sample 500 on
    # the second starts at the first sample at or after the first's end, from rest at its end
    assert second.start == pytest.approx(np.ceil(first.end / 0.001 - 1e-9) * 0.001, abs=1e-12)
    at = int(round(second.start / 0.001)) - 500
    assert np.allclose(q[at], [0.04, 0.0, -0.6, 0.0, 0.0], rtol=0, atol=1e-12) and not np.any(np.abs(qd[at]) > 1e-9)
    # every reference is the running job's plan at its own time, exactly
    for k in (0, 100, at - 1):
        t = (500 + k) * 0.001
        assert np.array_equal(q[k], first.plan.evaluate(t - first.start)[0])
    assert np.array_equal(q[at + 3], second.plan.evaluate((500 + at + 3) * 0.001 - second.start)[0])


def test_a_job_that_fails_its_check_is_refused_with_its_reason_and_changes_nothing(book):
    book.submit(JobRequest("good", LINE, "gcode"))
    before = published(book, 0, 50)
    for request, words in [
        (JobRequest("far", "G0 X200\n", "gcode", source="/parts/far.ngc"),
         r"job 'far': part program /parts/far.ngc, line 1 of far.ngc: x = 0.2 outside \[-0.15, 0.15\]"),
        (JobRequest("bad", "G2 X1\n", "gcode"), r"line 1: 'G2' is not supported"),
        (JobRequest("typo", LINE, "gcode", settings="{fed: 1}"), "has no parameter 'fed'"),
        (JobRequest("notyaml", LINE, "gcode", settings="{feed: [1"), "its settings are not YAML"),
        (JobRequest("timed", "t,x,y,z,alpha,beta\n1,0.0,0.0,-0.6,0,0\n2,0.01,0,-0.6,0,0\n", "csv"),
         "a job's tool path is planned: waypoints without t"),
        (JobRequest("weak", LINE.replace("X20", "X-20"), "gcode", settings="{leg_force: 10.0}"),
         "no timing within the limits"),
    ]:
        with pytest.raises(JobError, match=words):
            book.submit(request)
    assert [job.request.name for job in book.timeline] == ["good"] and not book.queue
    again = published(book, 50, 100)
    fresh = JobBook(HOLD, book.values, 0.001, book.folder.parent / "fresh")
    fresh.submit(JobRequest("good", LINE, "gcode"))
    assert np.array_equal(np.vstack([before[0], again[0]]), published(fresh, 0, 100)[0])


def test_cancel_brings_the_tool_to_rest_on_its_path_within_every_limit(book):
    job = book.submit(JobRequest("slow", SLOW, "gcode"))
    behind = book.submit(JobRequest("behind", LINE, "gcode"))
    published(book, 0, 3000)  # 3 s in, at the feed
    whole = job.plan.duration
    assert book.cancel(job.number, 3.0) is job and job.state == CANCELED
    assert job.cycle_time == whole and job.plan.duration < whole - 2.5  # as planned; what runs ends at the stop
    assert "canceled at t = 3.000 s: at rest on its path" in job.message
    assert f"at {np.round(job.plan.end_pose, 6).tolist()}, t = {job.end:.3f} s" in job.message
    stop = job.plan.end_pose
    assert -0.06 < stop[0] < -0.025 and np.allclose(stop[1:], HOLD[1:], atol=1e-12)  # on the line, short of its end
    # the stop itself: within every limit at 1 ms, on the programmed line, ending at rest
    limits = job.plan.limits

    class Reference:
        duration = job.plan.duration
        evaluate_many = staticmethod(job.plan.evaluate_many)

    times, q, qd, _ = assert_within(Reference, limits, feed=0.01)
    assert np.max(distance_to_polyline(q[:, :3], np.array([HOLD[:3], [-0.06, 0.0, -0.6]]))) < 1e-12
    assert job.end < 3.2 and not np.any(np.abs(job.plan.evaluate(job.plan.duration)[1]) > 1e-12)
    # before the cancel the path is what was published
    assert np.array_equal(job.plan.evaluate(2.999)[0], published_plan_value(book, job, 2.999))
    # the job behind it starts after the stop, planned again from where the tool stopped
    published(book, 3000, int(np.ceil(job.end / 0.001)) + 2)
    assert behind.state == RUNNING and np.allclose(behind.start_pose, stop, atol=0)
    assert book.done_by(job.end) == [job] and book.running is behind  # the canceled one, reported, runs no more
    assert np.allclose(behind.plan.end_pose, [0.02, 0, -0.6, 0, 0], atol=1e-12)


def published_plan_value(book, job, t):
    return book.reference(job.start + t)[0]


def test_cancel_of_a_queued_job_drops_it_and_of_a_finished_one_is_refused(book):
    first = book.submit(JobRequest("first", LINE, "gcode"))
    second = book.submit(JobRequest("second", LINE.replace("X20", "X-20"), "gcode"))
    assert book.cancel(second.number, 0.0) is second and second.state == CANCELED and list(book.queue) == [first]
    published(book, 0, 1)
    published(book, 1, int(np.ceil(first.end / 0.001)) + 10)
    assert book.cancel(first.number, first.end + 0.005) is None  # its path is over: nothing to cancel
    assert book.cancel(99, 0.0) is None


def test_each_job_is_measured_by_its_own_samples_and_reported_once(book):
    first = book.submit(JobRequest("first", LINE, "gcode"))
    published(book, 0, 1)
    published(book, 1, int(np.ceil(first.end / 0.001)) + 1)
    offset = np.array([0.0, 0.0, 0.001, 0.0, 0.0])  # an estimate 1 mm above the reference
    for k in range(int(np.ceil(first.end / 0.001)) + 1):
        t = k * 0.001
        assert book.measure(t, book.reference(t)[0] + offset) is (first if t <= first.end else None)
    assert first.count == int(np.floor(first.end / 0.001 + 1e-9)) + 1
    assert first.rms == pytest.approx(0.001, rel=1e-12) and first.largest == pytest.approx(0.001, rel=1e-12)
    assert book.done_by(first.end - 0.002) == []
    assert book.done_by(first.end) == [first] and first.state == COMPLETED and book.done_by(first.end + 1) == []


def test_a_job_from_a_file_names_its_moves_by_the_file(tmp_path, book):
    program = tmp_path / "bracket.ngc"
    program.write_text(LINE)
    job = book.submit(JobRequest.of_file(program))
    assert job.request.name == "bracket" and job.request.format == "gcode"
    assert job.plan.owner_at(0.1) == "line 2 of bracket.ngc"
    with pytest.raises(JobError, match=r"bracket.txt: a job is a part program \(.ngc, .nc, .gcode, .tap\) or a tool "
                                       r"path \(.csv, .yaml\)"):
        JobRequest.of_file(tmp_path / "bracket.txt")
    assert REFUSED == "refused"


def test_a_jobs_progress_number_and_running_state_are_what_its_feedback_says(book):
    """What the job server's feedback reports: the share of the planned cycle time passed (0 before the start, 1
    after the end, the fraction between), the job's number in the run (from 1), the running job until its result,
    an RMS of 0 before any sample."""
    first = book.submit(JobRequest("first", LINE, "gcode"))
    second = book.submit(JobRequest("second", LINE.replace("X20", "X-20"), "gcode"))
    assert (first.number, second.number) == (1, 2) and first.rms == 0.0 and first.progress(0.0) == 0.0
    assert book.running is None
    published(book, 0, 1)
    assert book.running is first and first.progress(-1.0) == 0.0
    assert first.progress(first.plan.duration / 4) == pytest.approx(0.25, abs=1e-12)
    assert first.progress(first.end + 5.0) == 1.0
    published(book, 1, int(np.ceil(first.end / 0.001)) + 2)
    assert book.running is second  # the first's references are all out; the second's are being published
    assert book.done_by(first.end) == [first] and book.running is second
    assert second.start > 0.4 and second.progress(second.start + second.plan.duration / 2) == pytest.approx(0.5)
    published(book, int(np.ceil(first.end / 0.001)) + 2, int(np.ceil(second.end / 0.001)) + 2)
    assert book.done_by(second.end) == [second] and book.running is None  # reported: no job runs
    assert first.cycle_time == first.plan.duration and second.cycle_time == second.plan.duration


def test_each_job_reads_its_own_copy_of_its_program(book):
    """Two jobs of one name: each keeps its own program (a job planned again when it starts, after a cancel
    before it, reads its own)."""
    first = book.submit(JobRequest("part", LINE, "gcode"))
    second = book.submit(JobRequest("part", LINE.replace("X20", "X-20"), "gcode"))
    copies = sorted(book.folder.rglob("part.ngc"))
    assert [path.read_text() for path in copies] == [LINE, LINE.replace("X20", "X-20")]
    published(book, 0, 100)
    book.cancel(first.number, 0.1)  # the second now starts from where the first stopped: planned again
    assert 0.1 < first.end < 0.25  # the stop begins at the cancel's time
    published(book, 100, int(np.ceil(first.end / 0.001)) + 2)
    assert book.running is second and np.allclose(second.plan.end_pose, [-0.02, 0, -0.6, 0, 0], atol=1e-12)


def test_a_queued_job_that_cannot_run_from_where_a_cancel_left_the_machine_is_refused_then(book):
    """Planned from the end of the job before it, a job is planned again from where that one stopped; one that
    cannot run from there (here its increment leaves the region) is refused with the reason when its turn comes,
    and the machine stays at rest where the canceled job stopped."""
    first = book.submit(JobRequest("first", SLOW, "gcode"))                            # to x = -0.06
    second = book.submit(JobRequest("second", "G21 G91\nG1 X200 F3000\n", "gcode"))  # +0.2: to x = 0.14
    third = book.submit(JobRequest("third", "G21 G90\nG1 X0 Y0 Z-600 F3000\n", "gcode"))
    assert second.state == QUEUED and second.report[0].startswith("planned feed: cycle time")
    published(book, 0, 1000)
    book.cancel(first.number, 1.0)
    changed = book.advance(first.end + 0.001)
    assert changed == [second, third] and second.state == REFUSED and book.refused == [second]
    assert third.start == first.end + 0.001  # the job behind the refused one starts at once, from the stop
    assert np.array_equal(third.start_pose, first.plan.end_pose)
    assert "x = 0.1" in second.message and "outside [-0.15, 0.15] (config limits.x)" in second.message
    assert second.start is None and book.timeline == [first, third]
    q, qd, _ = book.reference(first.end + 0.0005)  # at rest where the first stopped, until the third starts
    assert np.array_equal(q, first.plan.end_pose) and not qd.any()


def test_before_any_job_the_machine_holds_its_pose_at_rest(book):
    q, qd, qdd = book.reference(3.0)
    assert np.array_equal(q, HOLD) and q is not book.hold_pose and qd.shape == qdd.shape == (5,)
    assert not qd.any() and not qdd.any() and book.job_at(3.0) is None and book.measure(3.0, HOLD) is None


def test_a_later_jobs_errors_are_measured_against_its_own_time(book):
    """The second job starts after the first: its samples are measured against its own plan at t - its start."""
    first = book.submit(JobRequest("first", LINE, "gcode"))
    second = book.submit(JobRequest("second", LINE.replace("X20", "X-20"), "gcode"))
    published(book, 0, 1)
    published(book, 1, int(np.ceil(first.end / 0.001)) + 400)
    t = second.start + 0.2
    assert book.measure(t, book.reference(t)[0] + np.array([0.0, 0.002, 0.0, 0.0, 0.0])) is second
    assert second.rms == pytest.approx(0.002, rel=1e-12) and first.count == 0


def test_a_replay_of_the_jobs_events_gives_the_references_to_the_bit(book, tmp_path):
    """JobReplay (the scene's path ahead, a bag's replay): the events the job server sends (queued with the
    program and settings, started with the start pose and time, stopping with the cancel's time) give the
    reference the book gave, exactly, at every sample: the hold before, each job, the rest between, the stop."""
    from pm5dof_trajectory.jobs import JobReplay

    events = []
    first = book.submit(JobRequest("first", LINE.replace("M30", "G1 Y10"), "gcode", settings="{acceleration: 2.0}"))
    second = book.submit(JobRequest("second", SLOW, "gcode"))
    assert len(first.plan.timings) == 2  # two exact stops: an end event that cut a plan would show
    for job in (first, second):
        events.append({"number": job.number, "event": "queued", "job": job.request.name,
                       "program": job.request.program, "format": job.request.format,
                       "source": job.request.source, "settings": job.request.settings,
                       "start_pose": np.zeros(5), "time": 0.0})
    references = []
    for k in range(4000):
        t = k * 0.001
        for job in book.advance(t):
            events.append({"number": job.number, "event": "started", "job": job.request.name, "program": "",
                           "format": "", "source": "", "settings": "", "start_pose": job.start_pose,
                           "time": job.start})
        if k == 2500:
            book.cancel(second.number, t)
            events.append({"number": second.number, "event": "stopping", "job": "second", "program": "",
                           "format": "", "source": "", "settings": "", "start_pose": np.zeros(5), "time": t})
        references.append(book.reference(t))
        for job in book.done_by(t):  # as the server sends them: each job's end too, which changes nothing
            events.append({"number": job.number, "event": job.state, "job": job.request.name, "program": "",
                           "format": "", "source": "", "settings": "", "start_pose": np.zeros(5), "time": 0.0})
    assert [event["event"] for event in events][-2:] == ["stopping", "canceled"]
    replay = JobReplay(HOLD, book.values, 0.001, tmp_path / "replay")
    for event in events:
        replay.apply(event)
    assert replay.numbers == [1, 2] and len(replay.started) == 2
    times = np.arange(4000) * 0.001
    q, qd, qdd = replay.evaluate_many(times)
    for i, expected in enumerate(zip(*references, strict=True)):
        assert np.array_equal((q, qd, qdd)[i], np.array(expected)), i
    assert np.array_equal(replay.evaluate(1.234)[0], q[1234])
    # before the first job's start the hold pose; between the jobs the first's end pose at rest
    assert np.array_equal(q[0], HOLD) and second.start > first.end
    between = (times > first.end) & (times < second.start)
    assert np.all(q[between] == first.plan.end_pose) and not qd[between].any()



def test_a_job_behind_a_cancel_near_its_end_is_planned_from_the_stop_however_close(book):
    """A cancel close to a job's end stops it a little short: the job behind it starts from that stop, not from
    where its plan began."""
    first = book.submit(JobRequest("first", SLOW, "gcode"))
    behind = book.submit(JobRequest("behind", "G21 G90\nG1 X0 Y0 Z-600 F3000\n", "gcode"))
    published(book, 0, 1)
    near = int(round((first.end - 0.05) / 0.001))
    published(book, 1, near)
    book.cancel(first.number, near * 0.001)
    stop = first.plan.end_pose
    assert 0 < abs(stop[0] - (-0.06)) < 0.002
    published(book, near, int(np.ceil(first.end / 0.001)) + 2)
    assert np.array_equal(behind.start_pose, stop)


def test_a_cancel_where_the_tool_is_at_rest_stops_it_there_at_once(book):
    """A cancel at the job's first sample (not yet published: the tool has not moved) ends the job where it is,
    at once, the machine holding that pose; a path stopped at an exact stop between two moves ends there, the next
    move dropped (a tool at rest needs no braking, and must not run the move it is about to start)."""
    job = book.submit(JobRequest("line", LINE, "gcode"))
    book.advance(0.0)
    assert book.cancel(job.number, 0.0) is job and job.state == CANCELED
    assert job.plan.duration == 0.0 and np.array_equal(job.plan.end_pose, HOLD) and job.cycle_time > 0.4
    assert job.message == "canceled at t = 0.000 s: at rest on its path at [0.0, 0.0, -0.6, 0.0, 0.0], t = 0.000 s"
    assert book.done_by(0.0) == [job] and job.progress(0.0) == 0.0  # a path of no length: nothing done of it
    q, qd, _ = published(book, 0, 50)
    assert np.array_equal(q, np.tile(HOLD, (50, 1))) and not qd.any()
    square = book.submit(JobRequest("corner", "G21 G90 G61\nG1 X20 Y0 Z-600 F3000\nG1 Y20\nM30\n", "gcode"))
    at_stop = square.plan.starts[1]
    stopped = square.plan.stopped(at_stop)
    assert stopped.duration == pytest.approx(at_stop, abs=1e-12) and len(stopped.timings) == 1
    assert np.allclose(stopped.end_pose, [0.02, 0.0, -0.6, 0.0, 0.0], rtol=0, atol=1e-12)
    assert square.plan.duration > at_stop + 0.4  # the plan itself is left whole


def test_a_jobs_end_time_is_its_own_the_next_starts_there_and_a_cancel_there_is_too_late(book):
    """At exactly a job's end: a measurement there is the job's (after it, none's), the queued job starts there, and
    a cancel there finds the job over (it completes). Once the next has started there, the time is the next one's:
    the reference published there is its first, and a job's errors are measured from its first sample on."""
    first = book.submit(JobRequest("first", LINE, "gcode"))
    second = book.submit(JobRequest("second", LINE.replace("X20", "X0"), "gcode"))
    book.advance(0.0)
    assert book.job_at(first.end) is first and book.job_at(first.end + 1e-6) is None
    assert book.cancel(first.number, first.end) is None and first.state == RUNNING
    assert book.advance(first.end) == [second] and second.start == first.end
    assert book.done_by(first.end) == [first] and first.state == COMPLETED
    assert np.array_equal(book.reference(first.end)[0], second.plan.evaluate(0.0)[0])
    assert book.measure(first.end, second.start_pose + [0.0, 0.0, 0.003, 0.0, 0.0]) is second
    assert (second.count, first.count) == (1, 0) and second.rms == pytest.approx(0.003, rel=1e-12)
