"""A run's metrics from its bag in one pass, chunk by chunk: memory that does not grow with the run's length.

``summarise(path)`` gives what ``metrics.summary(read_run(path))`` gives, to the last bit, without holding the run:
the bag is read as columns a chunk at a time (``pm5dof_bag.columns``), the topics are joined on their sample
numbers as they come (``SampleJoin``: each topic's samples rise through the file, so a sample both sides have
passed is complete), and what a figure reduces over the whole run (a coordinate's error, the position norm, a
hop's latencies: 8 bytes a sample each) goes to a scratch file, reduced from it block by block as numpy reduces the
whole array (``pm5dof_bag.exact``: its pairwise sums, exact order statistics). The sums over a run's rows (the
forces' RMS and roughness) are carried from chunk to chunk in the order numpy's own reduction adds them
(``RowSums``). Memory: the reader's batch of chunks and a block of a series, whatever the run's length; disk:
128 bytes a sample in the scratch folder (``TMPDIR``), removed at the end.

A bag in which a topic's samples do not rise (none the recorder writes; a bag put together by hand) is summarised
in memory instead, by ``metrics.summary`` over the columns it needs: the same figures, the memory of the run.
"""
from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

from pm5dof_graph.topics import COORDINATES, DEFAULT_NAMESPACE, resolve

from . import exact, metrics
from .columns import Damage, McapColumns
from .reader import BagError, end_problems, misfit_problems, open_bag, parsed_custom, read_run
from .window import UNCUT, Window

# the fields of each topic the summary reads (None: all)
SUMMARY_FIELDS = {"truth": ["sample", "q"], "reference": ["sample", "q"], "estimate": ["sample", "q", "source"],
                  "command": ["sample", "force", "controller"], "leg_state": ["sample"], "plant_input": ["sample"],
                  "clock": [], "diagnostics": None}


class Unordered(Exception):
    """A topic's samples do not rise through the file: it cannot be joined as it streams."""


class Series:
    """One number a sample over a run, written to a scratch file block by block and read back whole (``load``)
    for its reduction."""

    def __init__(self, folder: Path, name: str, dtype=np.float64):
        self.path, self.dtype = Path(folder) / f"{name}.bin", np.dtype(dtype)
        self._handle = open(self.path, "wb")
        self.length = 0

    def append(self, values: np.ndarray) -> None:
        values = np.ascontiguousarray(values, dtype=self.dtype)
        self._handle.write(values.tobytes())
        self.length += len(values)

    def load(self) -> np.ndarray:
        self._handle.flush()
        return np.fromfile(self.path, dtype=self.dtype)

    def file(self) -> exact.FileSeries:
        """The series as written so far, to reduce block by block (``pm5dof_bag.exact``)."""
        self._handle.flush()
        return exact.FileSeries(self.path, self.dtype, self.length)

    def close(self) -> None:
        self._handle.close()


class RowSums:
    """The column sums of a run's rows, carried from block to block: ``np.add.reduce(rows, axis=0)`` over the whole
    run adds the rows one after another, so the sum so far is carried in as the first row of the next block's
    reduction (checked against numpy in ``tests/bag/test_columns.py``)."""

    def __init__(self):
        self.total, self.count = None, 0

    def add(self, rows: np.ndarray) -> None:
        if not len(rows):
            return
        stacked = rows if self.total is None else np.concatenate([self.total[None, :], rows])
        self.total = np.add.reduce(stacked, axis=0)
        self.count += len(rows)

    def mean(self, width: int) -> np.ndarray:
        if self.total is None:
            return np.mean(np.zeros((0, width)), axis=0)  # numpy's answer for no rows, warning included
        return self.total / self.count


def _rising(samples: np.ndarray, last) -> None:
    if len(samples) and ((last is not None and samples[0] <= last) or (np.diff(samples) <= 0).any()):
        raise Unordered


def _run(samples: np.ndarray, cut: int) -> bool:
    """Whether the first ``cut`` samples (rising) are consecutive numbers."""
    return cut > 0 and int(samples[cut - 1] - samples[0]) == cut - 1


class SampleJoin:
    """Two topics' rows joined on their sample numbers as ``np.intersect1d(..., return_indices=True)`` joins them,
    as they stream: ``on_match(samples, first_values, second_values)`` in rising sample order.

    Each ``add`` once both sides have rows matches every sample up to the lower of the two sides' last: what it
    leaves is the side ahead's samples past the other's last, which only a later row of the other could match
    (its samples rise). So when the rows end, every match has been made: there is nothing to finish."""

    def __init__(self, on_match):
        self.on_match = on_match
        self.pending = [None, None]
        self.last = [None, None]

    def add(self, side: int, samples: np.ndarray, *values: np.ndarray) -> None:
        _rising(samples, self.last[side])
        if not len(samples):
            return
        self.last[side] = samples[-1]
        held = self.pending[side]
        self.pending[side] = (samples, values) if held is None else (
            np.concatenate([held[0], samples]), tuple(np.concatenate([a, b]) for a, b in zip(held[1], values,
                                                                                               strict=True)))
        if self.last[1 - side] is not None:
            self._emit(min(self.last))

    def _emit(self, frontier) -> None:
        (first, first_values), (second, second_values) = self.pending
        cut_first = int(np.searchsorted(first, frontier, side="right"))
        cut_second = int(np.searchsorted(second, frontier, side="right"))
        if _run(first, cut_first) and _run(second, cut_second):  # two runs of consecutive samples: their overlap
            low, high = max(first[0], second[0]), min(first[cut_first - 1], second[cut_second - 1])
            count = max(int(high - low) + 1, 0)
            at_first = np.arange(int(low - first[0]), int(low - first[0]) + count)
            at_second = np.arange(int(low - second[0]), int(low - second[0]) + count)
            common = first[at_first]
        else:
            common, at_first, at_second = np.intersect1d(first[:cut_first], second[:cut_second], assume_unique=True,
                                                         return_indices=True)
        if len(common):
            self.on_match(common, [v[at_first] for v in first_values], [v[at_second] for v in second_values])
        self.pending = [(first[cut_first:], tuple(v[cut_first:] for v in first_values)),
                        (second[cut_second:], tuple(v[cut_second:] for v in second_values))]


class ErrorSeries:
    """The error (first - second) of two topics' 5-vectors joined on the sample, spilled a coordinate at a time:
    ``stats()`` is ``metrics.error_stats`` of the whole error."""

    def __init__(self, folder: Path, name: str, samples: bool = True):
        self.samples = Series(folder, f"{name}_samples", np.int64) if samples else None
        self.columns = [Series(folder, f"{name}_{c}") for c in COORDINATES]
        self.norm = Series(folder, f"{name}_norm")
        self.join = SampleJoin(self._matched)

    def _matched(self, samples, first, second) -> None:
        error = first[0] - second[0]
        if self.samples is not None:
            self.samples.append(samples)
        for i, column in enumerate(self.columns):
            column.append(error[:, i])
        self.norm.append(metrics.position_norm(error))

    def stats(self) -> dict:
        """``metrics.error_stats`` of the whole error, each series reduced block by block from its file."""
        stats = {name: coordinate_stats(column.file()) for name, column in zip(COORDINATES, self.columns,
                                                                               strict=True)}
        stats["position"] = norm_stats(self.norm.file())
        return stats

    def close(self) -> None:
        for series in (self.samples, *self.columns, self.norm):
            if series is not None:
                series.close()


def coordinate_stats(series: exact.FileSeries) -> dict:
    """``metrics.coordinate_stats`` of a spilled series."""
    return {"rms": exact.rms(series),
            "max": float(exact.maximum(series, transform=np.abs))}


def norm_stats(series: exact.FileSeries) -> dict:
    """``metrics.norm_stats`` of a spilled series."""
    return {"rms": exact.rms(series), "max": float(exact.maximum(series)),
            "mean": float(exact.mean(series))}


def latency_stats(series: exact.FileSeries) -> dict:
    """``metrics.latency_stats`` of a spilled series of nanoseconds, in ms."""
    return {"median": float(exact.median(series, 1e6)), "p99": float(exact.percentile(series, 99, 1e6)),
            "max": float(exact.maximum(series, transform=lambda values: values / 1e6))}


def _no_messages(path, topic: str, order: list) -> KeyError:
    return KeyError(f"{path}: no messages on {topic} (topics: {', '.join(order) or 'none'})")


class _Summary:
    """The consumers of one pass: every figure of ``metrics.summary``."""

    def __init__(self, folder: Path):
        self.tracking = ErrorSeries(folder, "tracking", samples=False)      # truth - reference
        self.estimation = ErrorSeries(folder, "estimation", samples=False)  # estimate - truth
        self.hops = {name: Series(folder, f"hop{i}", np.int64) for i, (name, _, _) in enumerate(metrics.HOPS)}
        self.hop_joins = {name: SampleJoin(self._hop(name)) for name, _, _ in metrics.HOPS}
        self.cycle = Series(folder, "cycle", np.int64)
        self.last_leg = None
        self.seen: dict[str, int] = {}
        self.times: dict[str, list] = {}  # clock and truth: [stamp min, stamp max, receive min, receive max]
        self.squares, self.rates = RowSums(), RowSums()
        self.last_force = self.last_stamp = None
        self.switches: list[list] = []
        self.last_law = None
        self.sources: Counter = Counter()
        self.diagnostics = None

    def _hop(self, name: str):
        def matched(samples, first, second):
            self.hops[name].append(second[0] - first[0])
        return matched

    def add(self, name: str, block) -> None:
        """One block of topic ``name``. Every topic with samples takes part in a join (the errors' or a hop's),
        whose ``add`` raises Unordered where its samples do not rise: so the commands and the leg states, whose
        sums here follow the file's order, are checked there too."""
        self.seen[name] = self.seen.get(name, 0) + len(block)
        fields = block.fields
        if name in ("clock", "truth"):
            times = [block.stamps.min(), block.stamps.max(), block.receive_times.min(), block.receive_times.max()]
            held = self.times.get(name)
            self.times[name] = times if held is None else [min(held[0], times[0]), max(held[1], times[1]),
                                                           min(held[2], times[2]), max(held[3], times[3])]
        if name == "diagnostics":
            self.diagnostics = {key: values[-1:] for key, values in fields.items()}
            return
        if name == "clock":
            return
        samples = fields["sample"]
        if name == "truth":
            self.tracking.join.add(0, samples, fields["q"])
            self.estimation.join.add(1, samples, fields["q"])
        elif name == "reference":
            self.tracking.join.add(1, samples, fields["q"])
        elif name == "estimate":
            self.estimation.join.add(0, samples, fields["q"])
            for source, count in zip(*np.unique(fields["source"], return_counts=True), strict=True):
                self.sources[str(source)] += int(count)
        if name == "command":
            self._command(samples, block.stamps, fields["force"], fields["controller"])
        if name == "leg_state":
            self._legs(block.receive_times)
        for hop, first, second in metrics.HOPS:
            if name in (first, second):
                self.hop_joins[hop].add(0 if name == first else 1, samples, block.receive_times)

    def _legs(self, receive) -> None:
        if self.last_leg is not None:
            receive = np.concatenate([[self.last_leg], receive])
        self.cycle.append(np.diff(receive))
        self.last_leg = receive[-1]

    def _command(self, samples, stamps, force, laws) -> None:
        self.squares.add(force ** 2)
        seconds = stamps / 1e9
        if self.last_force is not None:
            force_rows, seconds_rows = np.concatenate([self.last_force[None, :], force]), \
                np.concatenate([[self.last_stamp], seconds])
        else:
            force_rows, seconds_rows = force, seconds
        self.rates.add(np.abs(np.diff(force_rows, axis=0)) / np.diff(seconds_rows)[:, None])  # none of one row
        self.last_force, self.last_stamp = force[-1], seconds[-1]
        previous = self.last_law
        changes = [i for i in np.flatnonzero(laws[1:] != laws[:-1]) + 1]
        if previous is None or laws[0] != previous:
            changes.insert(0, 0)
        self.switches += [[int(samples[i]), str(laws[i])] for i in changes]
        self.last_law = laws[-1]

    def finish(self, path, namespace: str, order: list, custom: dict, partial: bool, problems: list) -> dict:
        for name in ("truth", "reference"):
            if name not in self.seen:
                raise _no_messages(path, resolve(name, namespace), order)
        result = {"path": str(path), "partial": partial, "problems": problems, "samples": int(self.seen["truth"]),
                  "tracking": self.tracking.stats(), "real_time_factor": self._real_time_factor()}
        if "estimate" in self.seen:
            result["estimation"] = self.estimation.stats()
            result["estimate_sources"] = {name: self.sources[name] for name in sorted(self.sources)}
        if "command" in self.seen:
            rms = np.sqrt(self.squares.mean(5))
            roughness = self.rates.mean(5) if self.rates.count else np.zeros(5)
            result["forces"] = {"rms": [float(v) for v in rms], "roughness": [float(v) for v in roughness]}
            result["controller_switches"] = self.switches
            result["controllers"] = list(dict.fromkeys(law for _, law in self.switches))
        result["latency_ms"] = self._latencies()
        if self.diagnostics is not None:
            result["diagnostics"] = metrics.diagnostics_of(self.diagnostics)
        machine = {part: custom[part] for part in ("sensors", "actuators") if part in custom}
        if machine:
            result["machine"] = machine
        return result

    def _real_time_factor(self):
        name = "clock" if "clock" in self.seen else "truth"
        if self.seen.get(name, 0) < 2:
            return float("nan")
        stamp_min, stamp_max, receive_min, receive_max = self.times[name]
        wall = (receive_max - receive_min) / 1e9
        sim = (stamp_max - stamp_min) / 1e9
        return sim / wall if wall > 0 else float("nan")

    def _latencies(self) -> dict:
        result = {}
        for name, first, second in metrics.HOPS:
            if self.seen.get(first) and self.seen.get(second) and self.hops[name].length:
                result[name] = latency_stats(self.hops[name].file())
        if self.seen.get("leg_state", 0) > 1:
            result["cycle"] = latency_stats(self.cycle.file())
        return result

    def close(self) -> None:
        self.tracking.close()
        self.estimation.close()
        for series in (*self.hops.values(), self.cycle):
            series.close()


def summarise(path, window: Window | None = None) -> dict:
    """``metrics.summary(read_run(path))``, read as it streams (the module's docstring); ``window``: of the
    messages in that part of the run alone (``pm5dof_bag.window``; the result says which, under ``window``)."""
    path = Path(path)
    window = None if window is None or window.whole else window
    mcap_path, metadata, info = open_bag(path)
    custom = parsed_custom(info)
    namespace = custom.get("namespace") or DEFAULT_NAMESPACE
    names = {resolve(name, namespace): name for name in SUMMARY_FIELDS}
    wanted = {topic: (None if SUMMARY_FIELDS[name] is None else set(SUMMARY_FIELDS[name]))
              for topic, name in names.items()}
    reader = McapColumns(mcap_path, wanted)
    span = [None, None]  # the simulated time the truth covers, window or not (for a window that misses it)
    with tempfile.TemporaryDirectory(prefix="pm5dof-summary-") as scratch:
        consumers = _Summary(Path(scratch))
        try:
            for block in reader.blocks():
                name = names[block.topic]
                if window is not None and name not in UNCUT:
                    if name == "truth" and len(block):
                        span = [block.stamps.min() if span[0] is None else min(span[0], block.stamps.min()),
                                block.stamps.max() if span[1] is None else max(span[1], block.stamps.max())]
                    block = window.cut(block)
                    if not len(block):
                        continue
                consumers.add(name, block)
        except Unordered:
            consumers.close()
            run = read_run(path, fields=SUMMARY_FIELDS)
            if window is not None:
                truth = run.by_name("truth").stamps
                span = [truth.min(), truth.max()] if len(truth) else span
                run = window.cut_run(run)
                _inside(mcap_path, window, len(run.by_name("truth")), span)
            return _windowed(metrics.summary(run), window)
        except Damage as exc:
            raise BagError(f"{mcap_path}: {exc}") from None
        state = reader.state
        problems = list(state.problems) + misfit_problems(state)
        if not state.counts and problems:
            raise BagError(f"{mcap_path}: nothing readable: {problems[0]}")
        problems += end_problems(info, metadata, state.counts)
        if window is not None and state.counts.get(resolve("truth", namespace)):
            _inside(mcap_path, window, consumers.seen.get("truth", 0), span)
        try:
            return _windowed(consumers.finish(path, namespace, state.order, custom, bool(problems), problems),
                             window)
        finally:
            consumers.close()


def _inside(mcap_path, window: Window, count: int, span) -> None:
    """BagError when no sample of the run lies in ``window`` (``span``: the ns of simulated time its truth covers)."""
    if count == 0:
        covers = f"t = {span[0] / 1e9:g} to {span[1] / 1e9:g} s" if span[0] is not None else "no time"
        raise BagError(f"{mcap_path}: no sample lies in the window {window.text()}: the run covers {covers}; "
                       f"give a window within it")


def _windowed(result: dict, window: Window | None) -> dict:
    if window is not None:
        result["window"] = window.as_list()
    return result


class _Held:
    """A series already in memory (a bag summarised in memory), read as a spilled one is."""

    def __init__(self, values: np.ndarray):
        self.values, self.length = values, len(values)

    def load(self) -> np.ndarray:
        return self.values

    def file(self) -> exact.ArraySeries:
        return exact.ArraySeries(self.values)

    def close(self) -> None:
        pass


class JoinedErrors:
    """``with JoinedErrors(path, {name: (first, field, second, field)}) as errors:`` one pass over a bag, each
    pair's error (first - second, joined on the sample as ``metrics.aligned`` joins them) in ``errors[name]``:
    an :class:`ErrorSeries` whose ``samples``, ``columns`` and ``norm`` load one at a time. A bag whose samples do
    not rise is joined in memory (``metrics.aligned``). KeyError for a topic the bag lacks, as ``aligned``; a pair
    named in ``optional`` whose topic the bag lacks is None instead."""

    def __init__(self, path, pairs: dict, optional=()):
        self.path, self.pairs, self.optional = Path(path), pairs, set(optional)
        self._scratch = None
        self.errors: dict = {}

    def __enter__(self) -> dict:
        mcap_path, _, info = open_bag(self.path)
        namespace = (info.get("custom_data") or {}).get("namespace") or DEFAULT_NAMESPACE
        fields: dict = {}
        for first, first_field, second, second_field in self.pairs.values():
            fields.setdefault(first, {"sample"}).add(first_field)
            fields.setdefault(second, {"sample"}).add(second_field)
        names = {resolve(name, namespace): name for name in fields}
        self._scratch = tempfile.TemporaryDirectory(prefix="pm5dof-join-")
        self.errors = {name: ErrorSeries(Path(self._scratch.name), name) for name in self.pairs}
        reader = McapColumns(mcap_path, {topic: fields[name] for topic, name in names.items()})
        try:
            for block in reader.blocks():
                name = names[block.topic]
                for key, (first, first_field, second, second_field) in self.pairs.items():
                    if name == first:
                        self.errors[key].join.add(0, block.fields["sample"], block.fields[first_field])
                    if name == second:
                        self.errors[key].join.add(1, block.fields["sample"], block.fields[second_field])
        except Unordered:
            self._in_memory(read_run(self.path, fields={name: sorted(f) for name, f in fields.items()}))
            return self.errors
        except Damage as exc:
            raise BagError(f"{mcap_path}: {exc}") from None
        held = {names[topic] for topic in reader.state.counts if topic in names}
        for key, (first, _, second, _) in self.pairs.items():
            missing = [name for name in (first, second) if name not in held]
            if missing and key in self.optional:
                self.errors[key].close()
                self.errors[key] = None
            elif missing:
                raise _no_messages(self.path, resolve(missing[0], namespace), reader.state.order)
        return self.errors

    def _in_memory(self, run) -> None:
        for series in self.errors.values():
            series.close()
        for key, (first, first_field, second, second_field) in self.pairs.items():
            if key in self.optional and not (run.has(first) and run.has(second)):
                self.errors[key] = None
                continue
            samples, a, b = metrics.aligned(run, first, first_field, second, second_field)
            error = a - b
            series = self.errors[key]
            series.samples, series.norm = _Held(samples), _Held(metrics.position_norm(error))
            series.columns = [_Held(error[:, i]) for i in range(error.shape[1])]

    def __exit__(self, *exc) -> None:
        for series in self.errors.values():
            if series is not None:
                series.close()
        if self._scratch is not None:
            self._scratch.cleanup()
