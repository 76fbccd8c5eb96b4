"""The scene rebuild as it was before it streamed (the whole bag read first, then every message sorted by log time
and written): the oracle ``test_rebuild.py`` holds the streaming one to."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pm5dof_bag.reader import BagError, read_run
from pm5dof_bag.writer import BagWriter, qos_yaml
from pm5dof_graph import topics
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import IntegratorParameters
from pm5dof_trajectory.signals import signal_from_values
from pm5dof_view.frames import Frames
from pm5dof_view.messages import scene_bytes, tracking_error_bytes
from pm5dof_view.rebuild import DRAWN, _defaults


def rebuild(bag_path, out, display_rate: float | None = None) -> dict:
    """Write ``out`` (a new bag folder): the bag at ``bag_path`` with its scene drawn anew, a frame every
    ``display_rate``-th of a second of simulated time (default: the run's scene's rate, else 30 Hz); what was
    written."""
    run = read_run(bag_path, keep_raw=True)
    recorded = run.custom_data.get("parameters") or {}
    plant, trajectory = (recorded.get(node) if isinstance(recorded, dict) else None for node in ("plant", "trajectory"))
    if not plant or not trajectory:
        raise BagError(f"{bag_path}: the bag holds no plant or trajectory parameters (its metadata's 'parameters'): "
                       f"its mechanism or its signal is unknown, so its scene cannot be drawn")
    scene_values = {**_defaults(), **(recorded.get("scene") or {})}
    rate = display_rate or scene_values["display_rate"]
    period = IntegratorParameters.from_values(plant).sample_period
    for name in ("truth", "estimate", "command"):
        if not run.has(name):
            raise BagError(f"{bag_path}: no {run.topic(name)} messages: the scene needs truth, estimate and command")
    try:
        signal = signal_from_values(trajectory)
    except (ValueError, KeyError) as exc:
        raise BagError(f"{bag_path}: its signal cannot be built again ({exc})") from exc
    frames = Frames(Mechanism.from_values(plant), signal, period, scene_values["ahead"],
                    scene_values["path_points"], int(round(scene_values["trail"] * rate)) + 1,
                    float(trajectory.get("duration", 0.0)) or None)
    truth, estimate, command = run.by_name("truth"), run.by_name("estimate"), run.by_name("command")
    estimates = {int(k): i for i, k in enumerate(estimate.fields["sample"])}
    commands = {int(k): i for i, k in enumerate(command.fields["sample"])}
    step = max(1, int(round(1.0 / (rate * period))))  # samples from one frame to the next
    drawn = {name: [] for name in DRAWN}  # (log time, stamp, bytes)
    last = len(truth) - 1
    for row, k in enumerate(truth.fields["sample"]):
        k = int(k)
        if k % step and row != last:  # every step-th sample, and the last, as the scene node ends
            continue
        i, j = estimates.get(k), commands.get(k)
        frame = frames.make(k, int(truth.stamps[row]), truth.fields["q"][row],
                            None if i is None else estimate.fields["q"][i],
                            True if i is None else bool(estimate.fields["valid"][i]),
                            "" if j is None else str(command.fields["controller"][j]))
        _keep(drawn, frame, int(truth.receive_times[row]))
    return _write(run, Path(out), drawn)


def _keep(drawn: dict, frame, log_time: int) -> None:
    drawn["scene"].append((log_time, frame.stamp_ns, scene_bytes(frame)))
    drawn["tracking_error"].append((log_time, frame.stamp_ns, tracking_error_bytes(frame)))


def _write(run, out: Path, drawn: dict) -> dict:
    writer = BagWriter(out)
    writer.custom_data.update({key: value if isinstance(value, str) else json.dumps(value)
                               for key, value in run.custom_data.items()})
    writer.custom_data["scene"] = "rebuilt by pm5dof-analyze --scene"
    messages = []
    for topic, data in run.topics.items():
        if topic in {run.topic(name) for name in DRAWN}:
            continue  # drawn anew below
        writer.add_topic(topic, data.type_name, qos_yaml("reliable", "volatile", 10000))
        messages += [(int(log), int(stamp), topic, raw) for log, stamp, raw in
                     zip(data.receive_times, data.stamps, data.raw, strict=True)]
    for name in DRAWN:
        topic = run.topic(name)
        writer.add_topic(topic, topics.type_name(name), qos_yaml("reliable", "volatile", 10000))
        messages += [(log, stamp, topic, raw) for log, stamp, raw in drawn[name]]
    order = np.argsort(np.array([m[0] for m in messages], dtype=np.int64), kind="stable")
    for index in order:
        log, stamp, topic, raw = messages[index]
        writer.write(topic, raw, log, stamp)
    writer.close(complete=not run.partial)
    return {"bag": str(out), "frames": len(drawn["scene"]),
            "messages": sum(entry["count"] for entry in writer.topics.values())}
