"""A bag's scene rebuilt (``pm5dof-analyze --scene RUN``): for a bag recorded before the scene node existed, or
to draw a bag again at another display rate.

Writes a new bag (rosbag2 layout, MCAP) holding every message of the run's bag as it was recorded, plus ``scene``
and ``tracking_error`` made by ``pm5dof_view.frames``, the scene node's own code, from the bag's truth, estimate
and command of each drawn sample and the run's signal and mechanism (built again from the parameters the bag
records). Live, the scene node draws the newest sample at each tick of wall time; rebuilt, a frame is drawn every
1/display_rate s of simulated time (and at the last sample): a frame of the same sample holds the same markers,
but for the path travelled (the frames' own).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from pm5dof_bag.columns import Damage, McapColumns
from pm5dof_bag.reader import BagError, bag_info, end_problems, misfit_problems, open_bag
from pm5dof_bag.writer import BagWriter, qos_yaml
from pm5dof_graph import topics
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import IntegratorParameters
from pm5dof_trajectory.signals import signal_from_values

from .frames import Frames
from .messages import scene_bytes, tracking_error_bytes
from .node_parameters import DISPLAY_RATE
from .node_parameters import PARAMETERS as SCENE_PARAMETERS

DRAWN = ("scene", "tracking_error")


def _defaults() -> dict:
    return {param.name: param.default for param in SCENE_PARAMETERS}


def rebuild(bag_path, out, display_rate: float | None = None) -> dict:
    """Write ``out`` (a new bag folder): the bag at ``bag_path`` with its scene drawn anew, a frame every
    ``display_rate``-th of a second of simulated time (default: the run's scene's rate, else 30 Hz); what was
    written. The old bag is read as it streams (``pm5dof_bag.columns``), so a run of any length is rebuilt in the
    memory of a few chunks; ``out`` is removed again if the bag turns out to lack what the scene needs."""
    run = bag_info(bag_path)
    recorded = run.custom_data.get("parameters") or {}
    plant, trajectory = (recorded.get(node) if isinstance(recorded, dict) else None for node in ("plant", "trajectory"))
    if not plant or not trajectory:
        raise BagError(f"{bag_path}: the bag holds no plant or trajectory parameters (its metadata's 'parameters'): "
                       f"its mechanism or its signal is unknown, so its scene cannot be drawn")
    scene_values = {**_defaults(), **(recorded.get("scene") or {})}
    rate = display_rate or scene_values["display_rate"]
    period = IntegratorParameters.from_values(plant).sample_period
    try:
        signal = signal_from_values(trajectory)
    except (ValueError, KeyError) as exc:
        raise BagError(f"{bag_path}: its signal cannot be built again ({exc})") from exc
    frames = Frames(Mechanism.from_values(plant), signal, period, scene_values["ahead"],
                    scene_values["path_points"], int(round(scene_values["trail"] * rate)) + 1,
                    float(trajectory.get("duration", 0.0)) or None)
    step = max(1, int(round(1.0 / (rate * period))))  # samples from one frame to the next
    out = Path(out)
    try:
        return _stream(run, bag_path, out, _Drawing(frames, step))
    except BaseException:
        import shutil

        shutil.rmtree(out, ignore_errors=True)
        raise


class _Drawing:
    """The frames of a streaming bag: every step-th truth sample and the last, each drawn once the estimate and
    the command of its sample have come (or their topics have passed it), in the order of the samples."""

    def __init__(self, frames: Frames, step: int):
        self.frames, self.step = frames, step
        self.pending: list = []           # truth rows to draw: (k, stamp, receive, q)
        self.estimates: dict = {}         # k -> (q, valid)
        self.commands: dict = {}          # k -> law
        self.passed = {"estimate": -1, "command": -1}
        self.last = None                  # the newest truth row (drawn at the end if no step fell on it)
        self.drawn_last = False

    def truth(self, samples, stamps, receive, q) -> None:
        for row in np.flatnonzero(samples % self.step == 0).tolist():
            self.pending.append((int(samples[row]), int(stamps[row]), int(receive[row]), q[row]))
        self.last = (int(samples[-1]), int(stamps[-1]), int(receive[-1]), q[-1])
        self.drawn_last = bool(samples[-1] % self.step == 0)

    def estimate(self, samples, q, valid) -> None:
        wanted = self._wanted(samples)
        self.estimates.update({int(samples[i]): (q[i], bool(valid[i])) for i in wanted})
        self.passed["estimate"] = max(self.passed["estimate"], int(samples.max()))

    def command(self, samples, laws) -> None:
        wanted = self._wanted(samples)
        self.commands.update({int(samples[i]): str(laws[i]) for i in wanted})
        self.passed["command"] = max(self.passed["command"], int(samples.max()))

    def _wanted(self, samples) -> list:
        """The rows a frame may need: those on a step, and the newest (the last truth row's may be any)."""
        newest = self.last[0] if self.last else -1
        return np.flatnonzero((samples % self.step == 0) | (samples >= newest - 1)).tolist()

    def ready(self, finished: bool = False) -> list:
        """The frames that can be drawn now: (log time, stamp, bytes) of each scene and tracking error."""
        made = []
        while self.pending:
            k = self.pending[0][0]
            if not finished and (self.passed["estimate"] < k or self.passed["command"] < k):
                break
            made += self._draw(*self.pending.pop(0))
        if finished and self.last is not None and not self.drawn_last:
            made += self._draw(*self.last)
        newest = self.last[0] if self.last else -1
        floor = self.pending[0][0] if self.pending else newest - 1
        for held in (self.estimates, self.commands):
            for k in [k for k in held if k < floor]:
                del held[k]
        return made

    def _draw(self, k, stamp, receive, q) -> list:
        estimate = self.estimates.get(k)
        frame = self.frames.make(k, stamp, q, None if estimate is None else estimate[0],
                                 True if estimate is None else estimate[1], self.commands.get(k, ""))
        return [(receive, frame.stamp_ns, "scene", scene_bytes(frame)),
                (receive, frame.stamp_ns, "tracking_error", tracking_error_bytes(frame))]

    @property
    def waiting_since(self):
        """The log time of the oldest frame not yet drawn (messages after it wait, so the bag stays in log-time
        order)."""
        return self.pending[0][2] if self.pending else None


FLUSH_AT = 200_000  # messages held for ordering at most (a topic that stops early cannot hold the bag back)


def _stream(run, bag_path, out: Path, drawing: _Drawing) -> dict:
    mcap_path, metadata, info = open_bag(bag_path)
    drawn_topics = {run.topic(name) for name in DRAWN}
    fields = {run.topic("truth"): {"sample", "q"}, run.topic("estimate"): {"sample", "q", "valid"},
              run.topic("command"): {"sample", "controller"}}

    class Wanted(dict):  # every topic: its raw bytes, and the fields above where the scene needs them
        def get(self, topic, default=None):
            return fields.get(topic, set()) if topic not in drawn_topics else False

    reader = McapColumns(mcap_path, Wanted(), raw=True)
    writer = BagWriter(out)
    writer.custom_data.update({key: value if isinstance(value, str) else json.dumps(value)
                               for key, value in run.custom_data.items()})
    writer.custom_data["scene"] = "rebuilt by pm5dof-analyze --scene"
    for name in DRAWN:
        writer.add_topic(run.topic(name), topics.type_name(name), qos_yaml("reliable", "volatile", 10000))
    held: list = []  # (log time, order, topic, stamp, bytes) waiting to be written in log-time order
    seen = set()
    frames = 0

    def flush(everything: bool) -> None:
        nonlocal held
        if not held:
            return
        held.sort(key=lambda m: (m[0], m[1]))
        since = drawing.waiting_since
        cut = len(held) if everything or since is None or len(held) > FLUSH_AT else \
            next((i for i, m in enumerate(held) if m[0] >= since), len(held))
        for log, _, topic, stamp, raw in held[:cut]:
            writer.write(topic, raw, log, stamp)
        held = held[cut:]

    try:
        for block in reader.blocks():
            topic = block.topic
            if topic not in seen:
                seen.add(topic)
                writer.add_topic(topic, block.type_name, qos_yaml("reliable", "volatile", 10000))
            order = len(held)
            held += [(log, order + i, topic, stamp, raw) for i, (log, stamp, raw) in
                     enumerate(zip(block.receive_times.tolist(), block.stamps.tolist(), block.raw, strict=True))]
            if topic == run.topic("truth"):
                drawing.truth(block.fields["sample"], block.stamps, block.receive_times, block.fields["q"])
            elif topic == run.topic("estimate"):
                drawing.estimate(block.fields["sample"], block.fields["q"], block.fields["valid"])
            elif topic == run.topic("command"):
                drawing.command(block.fields["sample"], block.fields["controller"])
            made = drawing.ready()
            frames += len(made) // 2
            held += [(log, len(held) + i, run.topic(name), stamp, raw) for i, (log, stamp, name, raw) in
                     enumerate(made)]
            flush(False)
    except Damage as exc:
        raise BagError(f"{mcap_path}: {exc}") from None
    for name in ("truth", "estimate", "command"):
        if run.topic(name) not in reader.state.counts:
            raise BagError(f"{bag_path}: no {run.topic(name)} messages: the scene needs truth, estimate and command")
    made = drawing.ready(finished=True)
    frames += len(made) // 2
    held += [(log, len(held) + i, run.topic(name), stamp, raw) for i, (log, stamp, name, raw) in enumerate(made)]
    flush(True)
    problems = [*reader.state.problems, *misfit_problems(reader.state),
                *end_problems(info, metadata, reader.state.counts)]
    writer.close(complete=not problems)
    return {"bag": str(out), "frames": frames, "messages": sum(entry["count"] for entry in writer.topics.values())}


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
        rate = None if args.display_rate is None else DISPLAY_RATE.check(args.display_rate, "--display-rate")
        written = rebuild(resolve(args.scene), out, rate)
    except (BagError, ConfigError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {written['bag']}: {written['frames']} scene frames, {written['messages']} messages (open it in "
          f"Foxglove with config/foxglove/pm5dof.json)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
