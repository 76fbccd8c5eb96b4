"""A bag's scene rebuilt (``pm5dof-analyze --scene RUN``): for a bag recorded before the scene node existed, or
to draw a bag again at another display rate.

Writes a new bag (rosbag2 layout, MCAP) holding every message of the run's bag as it was recorded, plus ``scene``
and ``tracking_error`` made from its reference, truth, estimate and command by ``pm5dof_view.frames``, the scene
node's own code: at the same display rate a rebuilt frame is the recorded one. Its mechanism is the one the run
recorded (its parameters in the bag).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from pm5dof_bag.reader import BagError, read_run
from pm5dof_bag.writer import BagWriter, qos_yaml
from pm5dof_graph import display, nodes, topics
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import IntegratorParameters, mechanism_from_values

from .frames import Frames
from .messages import scene_bytes, tracking_error_bytes

DRAWN = ("scene", "tracking_error")


def _defaults() -> dict:
    return {param.name: param.default for param in nodes.parameters("scene")}


def rebuild(bag_path, out, display_rate: float | None = None) -> dict:
    """Write ``out`` (a new bag folder): the bag at ``bag_path`` with its scene drawn anew; what was written."""
    run = read_run(bag_path, keep_raw=True)
    recorded = run.custom_data.get("parameters") or {}
    plant = recorded.get("plant") if isinstance(recorded, dict) else None
    if not plant:
        raise BagError(f"{bag_path}: the bag holds no plant parameters (run_info 'parameters'): its mechanism is "
                       f"unknown, so its scene cannot be drawn")
    scene_values = {**_defaults(), **(recorded.get("scene") or {})}
    rate = display_rate or scene_values["display_rate"]
    period = IntegratorParameters.from_values(plant).sample_period
    for name in ("reference", "truth", "estimate", "command"):
        if not run.has(name):
            raise BagError(f"{bag_path}: no {run.topic(name)} messages: the scene needs reference, truth, estimate "
                           f"and command")
    frames = Frames(Mechanism(*mechanism_from_values(plant)), display.frame_step(rate, period),
                    int(round(scene_values["ahead"] / period)), scene_values["path_points"],
                    int(round(scene_values["trail"] * rate)) + 1)
    reference, truth = run.by_name("reference"), run.by_name("truth")
    estimate, command = run.by_name("estimate"), run.by_name("command")
    by_sample = {name: {int(k): i for i, k in enumerate(data.fields["sample"])}
                 for name, data in (("reference", reference), ("estimate", estimate), ("command", command))}
    drawn = {name: [] for name in DRAWN}  # (log time, stamp, bytes)
    fed = 0
    for row, k in enumerate(truth.fields["sample"]):
        k = int(k)
        while fed <= k + frames.ahead_samples:  # the references the trajectory node had published by then
            if fed in by_sample["reference"]:
                frames.reference(fed, reference.fields["q"][by_sample["reference"][fed]])
            fed += 1
        frames.truth(k, int(truth.stamps[row]), truth.fields["q"][row])
        if k in by_sample["estimate"]:
            i = by_sample["estimate"][k]
            frames.estimate(k, estimate.fields["q"][i], bool(estimate.fields["valid"][i]))
        if k in by_sample["command"]:
            frames.command(k, str(command.fields["controller"][by_sample["command"][k]]))
        for frame in frames.ready():
            _keep(drawn, frame, int(truth.receive_times[row]))
    for frame in frames.ready(final=True):
        _keep(drawn, frame, int(truth.receive_times[-1]))
    return _write(run, Path(out), drawn)


def _keep(drawn: dict, frame, log_time: int) -> None:
    drawn["scene"].append((log_time, frame.stamp_ns, scene_bytes(frame)))
    if frame.error is not None:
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


def main(argv=None) -> int:
    from pm5dof_bag.analyze import resolve, run_folder
    from pm5dof_graph.params import ConfigError

    parser = argparse.ArgumentParser(prog="pm5dof-analyze --scene", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", type=Path, required=True, metavar="RUN", help="a run folder, its bag or .mcap")
    parser.add_argument("--out", type=Path, help="the new bag folder (default: RUN/bag_scene)")
    parser.add_argument("--display-rate", type=float, help="frames a second of simulated time (default: the run's)")
    args = parser.parse_args(argv)
    out = args.out or run_folder(args.scene) / "bag_scene"
    if out.exists() and any(out.iterdir()):
        print(f"error: {out} exists and is not empty; nothing was written: choose another --out", file=sys.stderr)
        return 2
    try:
        rate = None if args.display_rate is None else display.DISPLAY_RATE.check(args.display_rate, "--display-rate")
        written = rebuild(resolve(args.scene), out, rate)
    except (BagError, ConfigError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {written['bag']}: {written['frames']} scene frames, {written['messages']} messages (open it in "
          f"Foxglove with config/foxglove/pm5dof.json)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
