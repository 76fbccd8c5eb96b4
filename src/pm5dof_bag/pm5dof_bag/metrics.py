"""Metrics of one recorded run (pure functions of a :class:`pm5dof_bag.reader.Run`)."""
from __future__ import annotations

import numpy as np

from pm5dof_graph import status
from pm5dof_graph.topics import COORDINATES

from .reader import Run


def _by_sample(run: Run, name: str, field: str):
    data = run.by_name(name)
    return data.fields["sample"], data.fields[field]


def aligned(run: Run, first: str, first_field: str, second: str, second_field: str):
    """(samples, a, b): the two fields on the samples both topics have, in sample order."""
    samples_a, a = _by_sample(run, first, first_field)
    samples_b, b = _by_sample(run, second, second_field)
    common, index_a, index_b = np.intersect1d(samples_a, samples_b, return_indices=True)
    return common, a[index_a], b[index_b]


def position_norm(error: np.ndarray) -> np.ndarray:
    """|(ex, ey, ez)| of each row of an (n, 5) task-space error: the paper's position error."""
    return np.linalg.norm(error[:, :3], axis=1)


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values ** 2)))


def position_rms(error: np.ndarray) -> float:
    """The RMS of the position norm of an (n, 5) error: the one figure every table of the workbench quotes (the
    run summary, the studies, the benchmarks)."""
    return rms(position_norm(error))


def coordinate_stats(values: np.ndarray) -> dict:
    """RMS and max |e| of one coordinate's error over a run."""
    return {"rms": rms(values), "max": float(np.max(np.abs(values)))}


def norm_stats(norm: np.ndarray) -> dict:
    """RMS, max and mean of the position norm over a run."""
    return {"rms": rms(norm), "max": float(np.max(norm)), "mean": float(np.mean(norm))}


def error_stats(error: np.ndarray) -> dict:
    """RMS and max |e| per coordinate, and of the position norm |(ex, ey, ez)|."""
    stats = {name: coordinate_stats(error[:, i]) for i, name in enumerate(COORDINATES)}
    stats["position"] = norm_stats(position_norm(error))
    return stats


def tracking(run: Run) -> dict:
    """Truth against the reference (the paper's tracking error)."""
    _, truth, reference = aligned(run, "truth", "q", "reference", "q")
    return error_stats(truth - reference)


def estimation(run: Run) -> dict:
    """The FK estimate against the truth."""
    _, estimate, truth = aligned(run, "estimate", "q", "truth", "q")
    return error_stats(estimate - truth)


def estimate_sources(run: Run) -> dict:
    """How many samples each method answered (``source`` of /pm5dof/estimate): with the dnn estimator, the
    samples the network flagged and Newton's method answered instead count as ``newton``."""
    names, counts = np.unique(run.by_name("estimate").fields["source"], return_counts=True)
    return {str(name): int(count) for name, count in zip(names, counts, strict=True)}


def real_time_factor(run: Run) -> float:
    """Simulated time over the wall time between the first and last clock messages (the truth's, in a bag cut
    before its first /clock message was recorded)."""
    clock = run.by_name("clock") if run.has("clock") else run.by_name("truth")
    if len(clock) < 2:
        return float("nan")
    wall = (clock.receive_times.max() - clock.receive_times.min()) / 1e9  # whatever order they were written in
    sim = (clock.stamps.max() - clock.stamps.min()) / 1e9
    return sim / wall if wall > 0 else float("nan")


def forces(run: Run) -> dict:
    """RMS force per leg and the roughness mean |dF/dt| (the jitter of Fig. 13)."""
    samples, force = _by_sample(run, "command", "force")
    order = np.argsort(samples)
    force = force[order]
    stamps = run.by_name("command").stamps[order] / 1e9
    rate = np.abs(np.diff(force, axis=0)) / np.diff(stamps)[:, None] if len(force) > 1 else np.zeros((0, 5))
    return {"rms": [float(v) for v in np.sqrt(np.mean(force ** 2, axis=0))],
            "roughness": [float(v) for v in (rate.mean(axis=0) if len(rate) else np.zeros(5))]}


def latencies(run: Run) -> dict:
    """Per-hop latency (ms, median, 99th percentile and max) from the recorder's receive times of each sample's
    messages: plant (leg_state) -> fk (estimate) -> controller (command) -> plant (plant_input), and the whole
    cycle leg_state k -> leg_state k+1. Receive times are the recorder's, so they include its own lag."""
    def receive(name):
        if not run.has(name):
            return None
        data = run.by_name(name)
        return dict(zip(data.fields["sample"].tolist(), data.receive_times.tolist(), strict=True))

    legs, estimates, commands, inputs = (receive(n) for n in ("leg_state", "estimate", "command", "plant_input"))
    result = {}
    for (name, _, _), first, second in zip(HOPS, (legs, estimates, commands), (estimates, commands, inputs),
                                           strict=True):
        if first and second:
            values = np.array([second[k] - first[k] for k in first if k in second]) / 1e6
            if len(values):
                result[name] = latency_stats(values)
    if legs and len(legs) > 1:
        samples = sorted(legs)
        result["cycle"] = latency_stats(np.diff([legs[k] for k in samples]) / 1e6)
    return result


HOPS = (("leg_state->estimate", "leg_state", "estimate"), ("estimate->command", "estimate", "command"),
        ("command->plant_input", "command", "plant_input"))  # (name, from, to) of each hop ``latencies`` times


def latency_stats(values: np.ndarray) -> dict:
    """Median, 99th percentile and max of one hop's latencies (ms)."""
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99)), "max": float(np.max(values))}


def summary(run: Run) -> dict:
    result = {"path": str(run.path), "partial": run.partial, "problems": run.problems,
              "samples": int(len(run.by_name("truth"))), "tracking": tracking(run),
              "real_time_factor": real_time_factor(run)}
    if run.has("estimate"):
        result["estimation"] = estimation(run)
        result["estimate_sources"] = estimate_sources(run)
    if run.has("command"):
        result["forces"] = forces(run)
        result["controller_switches"] = controller_switches(run)
        result["controllers"] = list(dict.fromkeys(law for _, law in result["controller_switches"]))
    result["latency_ms"] = latencies(run)
    if run.has("diagnostics"):
        result["diagnostics"] = final_diagnostics(run)
    machine = {part: run.custom_data[part] for part in ("sensors", "actuators") if part in run.custom_data}
    if machine:  # the legs' sensor and drive models the run had (pm5dof_plant.hardware; not in earlier bags)
        result["machine"] = machine
    return result


def controller_switches(run: Run) -> list[list]:
    """[[sample, law], ...]: the law of the first command and each sample from which another law computed."""
    fields = run.by_name("command").fields
    order = np.argsort(fields["sample"], kind="stable")
    samples, laws = fields["sample"][order], fields["controller"][order]
    if not len(laws):
        return []
    changes = [0, *(np.flatnonzero(laws[1:] != laws[:-1]) + 1).tolist()]
    return [[int(samples[i]), str(laws[i])] for i in changes]


def final_diagnostics(run: Run) -> dict:
    """The plant's last report: status (its name), reason, mode and the realtime and refusal counts. A bag of
    an earlier version (status a free string, no reason) reads the same way."""
    return diagnostics_of(run.by_name("diagnostics").fields)


def diagnostics_of(fields) -> dict:
    """``final_diagnostics`` of the diagnostics topic's columns (their last row is the report)."""
    last = {key: (values[-1].item() if hasattr(values[-1], "item") else values[-1]) for key, values in fields.items()}
    state = last["status"]
    reason = last.get("reason", "")
    if isinstance(state, int):
        state = status.name(state)
    result = {"status": state, "reason": reason}
    result.update({key: last[key] for key in ("mode", "late_commands", "missing_commands", "rejected_commands")})
    return result


def format_summary(result: dict) -> str:
    partial = "  (PARTIAL: " + "; ".join(result["problems"]) + ")" if result["partial"] else ""
    lines = [f"bag: {result['path']}{partial}"]
    switches = result.get("controller_switches", [])
    laws = ", ".join(law if not i else f"{law} from sample {sample}" for i, (sample, law) in enumerate(switches))
    lines.append(f"samples: {result['samples']}, real-time factor {result['real_time_factor']:.2f}, "
                 f"controller(s): {laws}")
    if "diagnostics" in result:
        d = result["diagnostics"]
        state = f"{d['status']}: {d['reason']}" if d.get("reason") else d["status"]
        lines.append(f"plant: {state} ({d['mode']}); late {d['late_commands']}, missing {d['missing_commands']}, "
                     f"refused {d['rejected_commands']}")
    if result.get("machine"):
        lines.append("; ".join(f"{part}: {text}" for part, text in result["machine"].items()))
    if result.get("estimate_sources"):
        sources = result["estimate_sources"]
        counts = ", ".join(f"{name} {count}" for name, count in sorted(sources.items()))
        flagged = " (newton: the samples the network flagged)" if "dnn" in sources and "newton" in sources else ""
        lines.append(f"fk estimates by method: {counts}{flagged}")
    lines.append("tracking error (truth - reference):")
    lines.append("  coordinate      RMS          max")
    for name in (*COORDINATES, "position"):
        unit = "rad" if name in ("alpha", "beta") else "m"
        stats = result["tracking"][name]
        lines.append(f"  {name:<10} {stats['rms']:.4e} {stats['max']:.4e} {unit}")
    return "\n".join(lines)
