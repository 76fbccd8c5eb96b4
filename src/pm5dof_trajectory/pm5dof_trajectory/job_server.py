"""The trajectory node's job server: the ROS 2 action ``job`` (``pm5dof_msgs/action/Job``) of a run that holds its
pose (``--signal hold``), wired to a ``jobs.JobBook``, which does the work.

A goal is planned and checked when it comes: one that cannot run is refused (the result's outcome REFUSED, its
message the reason; the goal aborted) and changes nothing; one that can is queued (a ``queued`` event on
``jobs``, with its program) and runs when the jobs before it are over. Feedback comes at every 100th sample the
FK node estimates: the share of the cycle time passed, the tracking error as the machine measures it
(its FK estimate against the reference), the move. A cancel is taken at the first sample not yet published: the
tool comes to rest on its path within the limits. Each job's end (completed, canceled, refused, aborted by the
run's end) is an event on ``jobs`` too, so the bag holds every job.
"""
from __future__ import annotations

import tempfile

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future

from pm5dof_graph import messages
from pm5dof_graph.topics import JOB_ACTION

from .jobs import ABORTED, CANCELED, COMPLETED, REFUSED, JobBook, JobError, JobRequest

OUTCOMES = {COMPLETED: 0, CANCELED: 1, REFUSED: 2, ABORTED: 3}


class JobServer:
    """The action server of ``node`` (a TrajectoryNode whose signal holds a pose)."""

    def __init__(self, node, hold_pose):
        from pm5dof_msgs.action import Job

        self.node, self.Job = node, Job
        self.book = JobBook(hold_pose, node.params, node.sample_period, tempfile.mkdtemp(prefix="pm5dof_jobs_"))
        self.events = node.job_events
        self.waiting: dict[int, tuple[Future, object]] = {}  # job number: (its result's future, its goal handle)
        self.by_goal: dict[bytes, int] = {}
        node.reader("estimate", self.on_estimate)
        self.server = ActionServer(node, Job, JOB_ACTION[0], execute_callback=self.execute,
                                   goal_callback=lambda goal: GoalResponse.ACCEPT,
                                   cancel_callback=self.on_cancel)

    # ------------------------------------------------------------------ the reference
    def reference(self, t: float):
        for job in self.book.advance(t):
            if job.state == REFUSED:  # queued, but cannot run from where the job before it stopped
                self.finish(job)
            else:
                self.event(job, "started", message="\n".join(job.report))
        return self.book.reference(t)

    # ------------------------------------------------------------------ the action
    async def execute(self, goal_handle):
        goal = goal_handle.request
        request = JobRequest(goal.name or "job", goal.program, goal.format, goal.source, goal.settings)
        try:
            job = self.book.submit(request)
        except JobError as exc:
            self.event_words(request.name, "refused", request.source, str(exc))
            goal_handle.abort()
            return self.result(REFUSED, str(exc))
        future = Future()
        self.waiting[job.number] = (future, goal_handle)
        self.by_goal[bytes(goal_handle.goal_id.uuid)] = job.number
        self.event(job, "queued", program=request.program, message="\n".join(job.report))
        result = await future
        if result.outcome == OUTCOMES[CANCELED]:
            goal_handle.canceled()
        elif result.outcome == OUTCOMES[COMPLETED]:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def on_cancel(self, goal_handle):
        number = self.by_goal.get(bytes(goal_handle.goal_id.uuid))
        job = None if number is None else self.book.cancel(number, self.node.published * self.node.sample_period)
        if job is None:
            return CancelResponse.REJECT
        if job.start is None:  # it was queued: over now
            self.finish(job)
        else:  # its stop begins at the first sample not yet published (a replay of the bag stops it there too)
            self.event(job, "stopping", message=job.message)
        return CancelResponse.ACCEPT

    # ------------------------------------------------------------------ measuring
    def on_estimate(self, data: bytes) -> None:
        if not self.book.timeline:
            return
        estimate = self.node.decode("estimate", data)
        t = estimate["sample"] * self.node.sample_period
        job = self.book.measure(t, estimate["q"])
        if job is not None and estimate["sample"] % 100 == 0 and job.number in self.waiting:
            self.feedback(job, estimate["sample"], t)
        for done in self.book.done_by(t):
            self.finish(done)

    def feedback(self, job, sample: int, t: float) -> None:
        message = self.Job.Feedback()
        message.sample, message.progress, message.elapsed = sample, job.progress(t), t - job.start
        message.position_error, message.rms_error = job.last_error, job.rms
        message.move = job.plan.owner_at(t - job.start) or ""
        message.queued = len(self.book.queue)
        self.waiting[job.number][1].publish_feedback(message)

    # ------------------------------------------------------------------ results and events
    def result(self, state: str, message: str, job=None):
        result = self.Job.Result()
        result.outcome, result.message = OUTCOMES[state], message
        if job is not None:
            result.cycle_time = float(job.cycle_time)  # as planned; elapsed is what ran (to the stop, canceled)
            result.elapsed = float(job.plan.duration) if job.start is not None else 0.0
            result.start_sample = int(round(job.start / self.node.sample_period)) if job.start is not None else 0
            result.samples, result.rms_error, result.max_error = job.count, job.rms, job.largest
        return result

    def finish(self, job) -> None:
        state = job.state
        words = job.message or (f"completed in {job.plan.duration:.3f} s, RMS error {job.rms * 1e3:.4f} mm, max "
                                f"{job.largest * 1e3:.4f} mm over {job.count} samples")
        self.event(job, {COMPLETED: "completed", CANCELED: "canceled", REFUSED: "refused"}.get(state, "aborted"),
                   message=words)
        future, _ = self.waiting.pop(job.number, (None, None))
        if future is not None and not future.done():
            future.set_result(self.result(state, words, job))

    def abort_all(self, reason: str) -> None:
        """The run is over: every job not finished is aborted with ``reason``."""
        for number in list(self.waiting):
            job = next((j for j in [*self.book.timeline, *self.book.queue] if j.number == number), None)
            if job is None:
                continue
            job.state, job.message = ABORTED, reason
            self.finish(job)

    def event(self, job, event: str, program: str = "", message: str = "") -> None:
        period = self.node.sample_period
        if event in ("completed", "canceled"):
            sample = int(round(job.end / period))
        elif event in ("started", "stopping") and job.start is not None:
            sample = int(round((job.start if event == "started" else self.node.published * period) / period))
        else:
            sample = self.node.published
        request = job.request
        queued = event == "queued"
        self.node.send(self.events, "jobs", messages.job_event(
            sample, self.node.period_ns, job.number, request.name, event, request.source, program,
            request.format if queued else "", request.settings if queued else "",
            job.start_pose if event == "started" else (0.0,) * 5,
            {"started": job.start or 0.0, "stopping": self.node.published * period}.get(event, 0.0),
            job.cycle_time, job.rms, job.largest, message))

    def event_words(self, name: str, event: str, source: str, message: str) -> None:
        self.node.send(self.events, "jobs", messages.job_event(
            self.node.published, self.node.period_ns, 0, name, event, source, message=message))
