"""Jobs on a running machine: what the trajectory node's job server does with them, without ROS.

A run that takes jobs holds its pose (the signal kind ``hold``). A job is a part program (G-code) or a tool path of
waypoints with its feed settings (``JobRequest``); ``JobBook.submit`` plans it from the pose the machine will be at
when it starts (after the jobs before it) and checks it as the pre-flight check does: a job that fails is refused
with the reason (``JobError``) and changes nothing. Jobs run one after the other in the order they came (a job sent
while another runs is queued behind it), each starting at the first sample not yet published, from rest. The
reference at any time is the running job's planned path, or the pose the last one left the machine at.
``cancel`` drops a queued job, or brings the running one to rest on its path within the limits
(``PlannedPath.stopped``); the jobs behind it are planned again from where it stopped. ``measure`` adds a sample's
tracking error as the machine measures it (its FK estimate against the reference) to the job it belongs to.
"""
from __future__ import annotations

import re
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pm5dof_graph.params import ConfigError
from pm5dof_plant.model import WorkspaceError

from .part_program import SUFFIXES as PROGRAM_SUFFIXES
from .signals import SignalContext, signal_class
from .validation import check_trajectory

FORMATS = {"gcode": (".ngc", "part_program"), "csv": (".csv", "tool_path"), "yaml": (".yaml", "tool_path")}
# a job's file by its suffix: part_program's G-code suffixes, tool_path's CSV and YAML
SUFFIXES = {**dict.fromkeys(PROGRAM_SUFFIXES, "gcode"), ".csv": "csv", ".yaml": "yaml", ".yml": "yaml"}
QUEUED, RUNNING, COMPLETED, CANCELED, REFUSED, ABORTED = "queued", "running", "completed", "canceled", "refused", \
    "aborted"


class JobError(ValueError):
    """A job that cannot run: the message says why and what to do."""


@dataclass(frozen=True)
class JobRequest:
    """A job as a client sends it: its ``program`` text in ``format`` (gcode, csv or yaml), ``settings`` the
    signal's parameters for it (a YAML mapping, "" for none), ``source`` where it came from."""

    name: str
    program: str
    format: str
    source: str = ""
    settings: str = ""

    @classmethod
    def of_file(cls, path, name: str = "", settings: str = "") -> "JobRequest":
        from pm5dof_graph.text_files import read_text

        path = Path(path)
        kind = SUFFIXES.get(path.suffix.lower())
        if kind is None:
            programs = ", ".join(suffix for suffix, kind in SUFFIXES.items() if kind == "gcode")
            raise JobError(f"{path}: a job is a part program ({programs}) or a tool path (.csv, .yaml)")
        return cls(name or path.stem, read_text(path, "a job's program", JobError), kind, str(path.resolve()),
                   settings)


@dataclass
class Job:
    """A job in the book: its request, its plan, when it runs and what was measured of it."""

    number: int
    request: JobRequest
    plan: object                      # planned_path.PlannedPath
    start_pose: np.ndarray
    state: str = QUEUED
    start: float | None = None        # s: its first sample's time
    message: str = ""
    squares: float = 0.0
    largest: float = 0.0
    count: int = 0
    last_error: float = 0.0
    report: list = field(default_factory=list)
    reported: bool = False            # its result has been given
    planned_duration: float | None = None  # the whole path's, kept when a cancel shortens the plan

    @property
    def cycle_time(self) -> float:
        """s: as planned (a canceled job's plan ends at its stop; this stays the whole path's)."""
        return self.planned_duration if self.planned_duration is not None else self.plan.duration

    @property
    def end(self) -> float | None:
        return None if self.start is None else self.start + self.plan.duration

    @property
    def rms(self) -> float:
        return float(np.sqrt(self.squares / self.count)) if self.count else 0.0

    def progress(self, t: float) -> float:
        if self.start is None or self.plan.duration <= 0:
            return 0.0
        return float(np.clip((t - self.start) / self.plan.duration, 0.0, 1.0))


class JobBook:
    """The jobs of a run: the queue, the running one and the reference they make.

    ``values``: the trajectory node's values (its mechanism, its force limit); ``folder``: where each job's program
    is written for its signal to read; ``sample_period``: the run's."""

    def __init__(self, hold_pose, values: Mapping, sample_period: float, folder):
        self.hold_pose = np.asarray(hold_pose, dtype=float)  # where the machine is before the first job
        self.values, self.sample_period, self.folder = values, sample_period, Path(folder)
        self.queue: deque[Job] = deque()  # waiting, in the order they came
        self.timeline: list[Job] = []     # started (their references published from their start), in order
        self.refused: list[Job] = []
        self.count = 0

    @property
    def pose(self) -> np.ndarray:
        """Where the machine is left when the jobs started so far are over."""
        return self.timeline[-1].plan.end_pose if self.timeline else self.hold_pose

    @property
    def running(self) -> Job | None:
        """The job whose references are being published (started, not yet reported), or None."""
        return next((job for job in reversed(self.timeline) if job.state in (RUNNING, CANCELED)
                     and not job.reported), None)

    # ------------------------------------------------------------------ planning
    def plan(self, request: JobRequest, start_pose):
        """The request's signal planned from ``start_pose``, checked as the pre-flight check does (JobError)."""
        import yaml

        if request.format not in FORMATS:
            raise JobError(f"job {request.name!r}: format {request.format!r}: expected one of {', '.join(FORMATS)}")
        suffix, kind = FORMATS[request.format]
        try:
            settings = yaml.safe_load(request.settings) if request.settings.strip() else {}
        except yaml.YAMLError as exc:
            raise JobError(f"job {request.name!r}: its settings are not YAML: {exc}") from None
        if not isinstance(settings, dict):
            raise JobError(f"job {request.name!r}: its settings must be a mapping of the signal's parameters "
                           f"(\"{{feed: 0.03}}\"), got {request.settings!r}")
        if "path" in settings:
            raise JobError(f"job {request.name!r}: 'path' is the job's program itself, not a setting")
        # the copy the signal reads, named as the client's file (the moves' words name it), one folder a job
        stem = Path(request.source).stem if request.source else request.name
        folder = self.folder / f"{self.count + 1:03d}"
        folder.mkdir(parents=True, exist_ok=True)
        program = folder / f"{re.sub(r'[^A-Za-z0-9_.-]', '_', stem) or 'job'}{suffix}"
        program.write_text(request.program)
        context = SignalContext(request.name, np.asarray(start_pose, dtype=float), self.values)
        try:
            signal = signal_class(kind).build(context, {**settings, "path": str(program)})
        except (ConfigError, ValueError) as exc:
            raise JobError(f"job {request.name!r}: {self._words(exc, program, request)}") from None
        plan = getattr(signal, "planned", None)
        if plan is None:
            raise JobError(f"job {request.name!r}: a job's tool path is planned: waypoints without t (and the "
                           f"default signal.timing: planned)")
        try:
            mechanism = context.mechanism()
            check_trajectory(signal, mechanism, plan.duration, self.sample_period, context.force_limit())
        except WorkspaceError as exc:
            raise JobError(f"job {request.name!r}: {self._words(exc, program, request)}") from None
        return plan

    @staticmethod
    def _words(exc, program: Path, request: JobRequest) -> str:
        """An error's words with the job's own file named by where it came from (not the copy the signal read)."""
        source = Path(request.source) if request.source else Path(request.name + program.suffix)
        return str(exc).replace(str(program), str(source)).replace(program.name, source.name)

    def submit(self, request: JobRequest) -> Job:
        """The job queued behind the others (planned from where they leave the machine); JobError if it cannot
        run, and then nothing changes."""
        plan = self.plan(request, self.queue[-1].plan.end_pose if self.queue else self.pose)
        self.count += 1
        job = Job(self.count, request, plan, plan.start.copy())
        job.report = plan.report()
        self.queue.append(job)
        return job

    # ------------------------------------------------------------------ the timeline
    def advance(self, t: float) -> list[Job]:
        """Before the reference of time ``t`` is published: once the last job started has ended by ``t``, the next
        queued job starts at ``t`` (planned again if the machine is not where its plan starts, and refused then
        if it cannot run from there). The jobs that started or were refused."""
        changed = []
        while self.queue and (not self.timeline or t >= self.timeline[-1].end - 1e-12):
            job = self.queue.popleft()
            if not np.allclose(job.start_pose, self.pose, rtol=0, atol=1e-12):
                try:
                    job.plan = self.plan(job.request, self.pose)
                    job.start_pose, job.report = self.pose.copy(), job.plan.report()
                except JobError as exc:
                    job.state, job.message = REFUSED, str(exc)
                    self.refused.append(job)
                    changed.append(job)
                    continue
            job.state, job.start = RUNNING, t
            self.timeline.append(job)
            changed.append(job)
        return changed

    def job_at(self, t: float) -> Job | None:
        """The started job whose path covers time ``t``, or None."""
        for job in reversed(self.timeline):
            if job.start <= t:
                return job if t <= job.end + 1e-12 else None
        return None

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at time ``t`` (after ``advance(t)``)."""
        for job in reversed(self.timeline):
            if job.start <= t:
                if t < job.end:
                    return job.plan.evaluate(t - job.start)
                return job.plan.end_pose.copy(), np.zeros(5), np.zeros(5)
        return self.hold_pose.copy(), np.zeros(5), np.zeros(5)

    def cancel(self, number: int, t: float) -> Job | None:
        """Cancel job ``number`` from time ``t`` (the first sample not yet published): a queued one is dropped; a
        started one whose path is not over by ``t`` is brought to rest on its path within the limits, its end
        moved to that stop (the jobs queued behind it are planned again from there when they start). None if the
        job is neither (over, or unknown)."""
        for job in list(self.queue):
            if job.number == number:
                self.queue.remove(job)
                job.state, job.message = CANCELED, "canceled before it started"
                self.refused.append(job)
                return job
        job = next((job for job in self.timeline if job.number == number), None)
        if job is None or job.state != RUNNING or t >= job.end:
            return None
        job.planned_duration = job.plan.duration
        job.plan = job.plan.stopped(max(t - job.start, 0.0))
        job.state = CANCELED
        job.message = (f"canceled at t = {t:.3f} s: at rest on its path at {np.round(job.plan.end_pose, 6).tolist()}"
                       f", t = {job.end:.3f} s")
        return job

    def measure(self, t: float, estimate) -> Job | None:
        """Add the tracking error at sample time ``t`` (the FK estimate's position against the reference's) to the
        job whose path covers ``t``; that job, or None."""
        job = self.job_at(t)
        if job is None:
            return None
        reference = job.plan.evaluate(t - job.start)[0]
        error = float(np.linalg.norm(np.asarray(estimate, dtype=float)[:3] - reference[:3]))
        job.squares += error ** 2
        job.largest = max(job.largest, error)
        job.count += 1
        job.last_error = error
        return job

    def done_by(self, t: float) -> list[Job]:
        """The started jobs the machine has run to their end by measured time ``t`` (completed, or canceled and at
        rest), each once."""
        out = []
        for job in self.timeline:
            if not job.reported and t >= job.end - 1e-12:
                if job.state == RUNNING:
                    job.state = COMPLETED
                job.reported = True
                out.append(job)
        return out


class JobReplay:
    """A run's jobs planned again from their events (``/pm5dof/jobs``: what each was, where it started, where its
    stop began), as a signal: ``evaluate_many`` gives the reference the trajectory node published, to the bit (the
    planning is deterministic). The scene node draws the path ahead and the tracking error from it; a bag's jobs
    replay from it."""

    def __init__(self, hold_pose, values: Mapping, sample_period: float, folder):
        self.book = JobBook(hold_pose, values, sample_period, folder)
        self.requests: dict[int, JobRequest] = {}
        self.started: list[tuple[float, object]] = []  # (start time, plan), in order
        self.numbers: list[int] = []
        self.name, self.kind, self.duration = "jobs", "hold", None

    def apply(self, event: Mapping) -> None:
        """Take one event (a decoded JobEvent: ``number``, ``event``, ``job``, ``program``, ``format``,
        ``settings``, ``start_pose``, ``time``)."""
        number, kind = int(event["number"]), event["event"]
        if kind == "queued":
            self.requests[number] = JobRequest(event["job"], event["program"], event["format"], event["source"],
                                               event["settings"])
        elif kind == "started" and number in self.requests:
            plan = self.book.plan(self.requests[number], np.asarray(event["start_pose"], dtype=float))
            self.started.append((float(event["time"]), plan))
            self.numbers.append(number)
        elif kind == "stopping" and number in self.numbers:
            i = self.numbers.index(number)
            start, plan = self.started[i]
            self.started[i] = (start, plan.stopped(float(event["time"]) - start))

    def evaluate(self, t: float):
        q, qd, qdd = self.evaluate_many([t])
        return q[0], qd[0], qdd[0]

    def evaluate_many(self, times):
        times = np.atleast_1d(np.asarray(times, dtype=float))
        q = np.tile(self.book.hold_pose, (len(times), 1))
        qd, qdd = np.zeros((len(times), 5)), np.zeros((len(times), 5))
        for start, plan in self.started:  # in order: a later job's times overwrite what an earlier one left
            after = times >= start
            q[after], qd[after], qdd[after] = plan.end_pose, 0.0, 0.0
            inside = after & (times < start + plan.duration)
            if inside.any():
                q[inside], qd[inside], qdd[inside] = plan.evaluate_many(times[inside] - start)
        return q, qd, qdd

    def title(self) -> str:
        return f"the jobs of the run ({len(self.started)} started)"

    def locate(self, t: float) -> str:
        return ""
