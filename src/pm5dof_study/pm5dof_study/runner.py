"""Running a study's points on Dask (``dask.distributed``): a LocalCluster of one single-threaded worker process per
core by default, or the workers of an existing scheduler, so that the same study runs on a laptop or a cluster.

The output folder ``DIR`` holds ``spec.yaml`` (the spec as given), ``points/<id>/`` (``pm5dof_study.point``),
``points.csv``, ``summary.json`` and the figures. A point is done when its ``metrics.json`` is there (written last,
in one rename), so a study started again runs only the points that are not: after Ctrl-C, a worker killed (Dask
reschedules its point on another worker), or a failed point (which is tried again). A failed point is reported
with its error and does not stop the others. With ``--scheduler``, ``DIR`` must be on a file system the workers
share, and the workers run from this repository's environment (``scripts/setup.sh``).
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import results
from .point import ERROR, METRICS, PointError, run_point
from .spec import Study

PROGRESS_PERIOD = 5.0  # s between progress lines when the output is not a terminal
WORKER_WAIT = 120.0  # s an existing scheduler may take to have a worker


@dataclass
class Outcome:
    done: int = 0
    failed: dict[str, str] = field(default_factory=dict)   # id -> error
    skipped: int = 0                                        # done by an earlier start
    interrupted: bool = False
    seconds: float = 0.0


def point_done(folder: Path, layout: str, bags: bool = False) -> bool:
    """Whether the point in ``folder`` ran in ``layout`` (and, ``bags``, has its bag)."""
    try:
        ran = json.loads((folder / METRICS).read_text()).get("layout") == layout
    except (OSError, ValueError, AttributeError):  # none, or damaged (not JSON, not an object): run it again
        return False
    return ran and (not bags or layout == "graph" or (folder / "bag" / "metadata.yaml").exists())


def prepare(study: Study, out: Path) -> None:
    """The output folder, with the spec as given (a spec changed since an earlier start keeps the points the two
    share: a point's id is a hash of what its run depends on)."""
    (out / "points").mkdir(parents=True, exist_ok=True)
    if study.path:
        (out / "spec.yaml").write_text(study.path.read_text())


def make_client(workers: int | None, scheduler: str | None, security=None):
    """A client of the scheduler at ``scheduler`` (``security``: Dask's TLS settings for a tls:// address), else
    of a LocalCluster of ``workers`` processes (and the cluster)."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return (Client(scheduler, security=security) if security is not None else Client(scheduler)), None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


class Progress:
    """Points done, failed and the time left: tqdm's bar on a terminal, else a line every PROGRESS_PERIOD s."""

    def __init__(self, total: int, quiet: bool):
        self.total, self.quiet, self.done, self.failed = total, quiet, 0, 0
        self.started = self.shown = time.monotonic()
        self.bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="point", desc="study", file=sys.stderr)

    def update(self, failed: bool) -> None:
        self.done += not failed
        self.failed += failed
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
        elif not self.quiet and (time.monotonic() - self.shown >= PROGRESS_PERIOD or self.count == self.total):
            self.shown = time.monotonic()
            print(self.line(), file=sys.stderr, flush=True)

    @property
    def count(self) -> int:
        return self.done + self.failed

    def line(self) -> str:
        elapsed = time.monotonic() - self.started
        left = elapsed / self.count * (self.total - self.count) if self.count else float("nan")
        return (f"study: {self.count}/{self.total} points, {self.done} done, {self.failed} failed, "
                f"{elapsed:.0f} s so far, about {left:.0f} s left")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_study(study: Study, out: Path, workers: int | None = None, scheduler: str | None = None,
              composed: bool = False, quiet: bool = False, bags: bool = False, security=None) -> Outcome:
    """Run the points of ``study`` that ``out`` does not hold yet, then write its tables and figures."""
    from dask.distributed import as_completed

    prepare(study, out)
    ids = {study.point_id(point): point for point in study.points}
    todo = {pid: point for pid, point in ids.items() if not point_done(out / "points" / pid, study.layout, bags)}
    outcome = Outcome(skipped=len(ids) - len(todo))
    started = time.monotonic()
    if not quiet:
        print(f"study {study.name}: {len(ids)} points ({study.layout} layout, {study.duration:g} s each); "
              + (f"{outcome.skipped} done before, " if outcome.skipped else "") + f"{len(todo)} to run; output {out}"
              + "\n" + results.settle_text(study.settle, study.duration, study.settle_given),
              file=sys.stderr, flush=True)
    if todo:
        client, cluster = make_client(workers, scheduler, security)
        progress = Progress(len(todo), quiet)
        futures = {}
        try:
            if scheduler:  # a cluster's workers may still be joining: the points wait for the first one
                try:
                    client.wait_for_workers(1, timeout=WORKER_WAIT)
                except TimeoutError:
                    raise RuntimeError(f"no worker joined the scheduler {scheduler} within {WORKER_WAIT:g} s: start "
                                       f"one (dask worker {scheduler}) in this repository's environment") from None
            if not quiet:
                count = len(client.scheduler_info(n_workers=-1)["workers"])
                print(f"dask: {count} workers ({scheduler or 'LocalCluster'})", file=sys.stderr, flush=True)
            for pid, point in todo.items():
                future = client.submit(run_point, study, point, str(out / "points" / pid), study.layout, composed,
                                       bags, key=f"point-{pid}-{time.monotonic_ns()}", pure=False)
                futures[future] = pid
            for future in as_completed(futures):
                pid = futures[future]
                if future.status == "finished":
                    outcome.done += 1
                    progress.update(False)
                    continue
                error = future.exception()
                text = str(error) if isinstance(error, PointError) else f"{type(error).__name__}: {error}"
                if not (out / "points" / pid / ERROR).exists():  # a worker that died mid-point wrote nothing
                    (out / "points" / pid / ERROR).write_text(text + "\n")
                outcome.failed[pid] = text
                progress.update(True)
        except KeyboardInterrupt:
            outcome.interrupted = True
            client.cancel(list(futures))
        finally:
            progress.close()
            client.close()
            if cluster is not None:
                cluster.close()
    outcome.seconds = time.monotonic() - started
    write_results(study, out)
    return outcome


def rows(study: Study, out: Path) -> list[dict]:
    """A row per point of the study (``results``): done, failed or not run."""
    result = []
    for point in study.points:
        pid = study.point_id(point)
        folder = out / "points" / pid
        row = {"id": pid, **study.used[pid], "metrics": {}}
        if point_done(folder, study.layout):
            row.update(status="done", metrics=json.loads((folder / METRICS).read_text()))
        elif (folder / ERROR).exists():
            row.update(status="failed", error=(folder / ERROR).read_text().strip())
        else:
            row.update(status="not run")
        result.append(row)
    return result


def write_results(study: Study, out: Path) -> dict:
    """``points.csv``, ``summary.json`` and the figures of the points done so far."""
    table = rows(study, out)
    results.write_points(table, out / "points.csv")
    summary = results.summarise(table)
    summary.update(name=study.name, layout=study.layout, duration=study.duration, settle=study.settle,
                   settle_given=study.settle_given,
                   not_run=sum(row["status"] == "not run" for row in table), orderings=results.orderings(table))
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    results.plot_study(table, out)
    return summary
