#!/usr/bin/env python3
"""How the analysis of a bag grows with the run's length: memory and time per sample, beside reading the file.

    python benchmarks/analysis_scaling.py [--seconds 60 600 3600] [--work DIR] [--old-up-to 240]

Builds bags of the given lengths (simulated seconds at 1 kHz) from a real recorded run: the plain closed loop of
case 2 under computed torque, 1.5 s, recorded as the graph records it, with its scene drawn by
``pm5dof-analyze --scene`` (30 frames a second). Its messages are repeated, each message's stamp and sample number
moved on, and written by the recorder's own writer (``pm5dof_bag.writer``: 768 KiB zstd chunks), so a bag holds
the topics, rates, sizes and compression of a recording. The bags are kept in ``--work`` and reused.

For each bag, each in a fresh process (its peak resident memory is that process's own ``ru_maxrss``):
- ``read file``: the file's bytes read, 16 MiB at a time;
- ``decompress``: its records walked and every chunk decompressed and checked (what any reader must do);
- ``summarise``: ``pm5dof_bag.streaming.summarise``, the end-of-run summary and ``pm5dof-analyze``'s figures;
- ``before``: the message-by-message reader the workbench had (kept as ``tests/bag/message_reader.py``) and
  ``metrics.summary``, for bags up to ``--old-up-to`` seconds (its memory grows about 7 kB a sample).
It prints, per bag: samples, bag size, then each measurement's wall time, peak memory and their per-sample figures,
and summarise's time over decompress's (the ratio, measured side by side in one run, is what carries across
machines).
"""
from __future__ import annotations

import argparse
import json
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE_SECONDS = 1.5


def template(work: Path) -> Path:
    """The recorded run the bags are made of (made once)."""
    scene = work / "template" / "bag_scene"
    if (scene / "metadata.yaml").exists():
        return scene
    from pm5dof_bag.loop_bag import LoopRecorder
    from pm5dof_bag.recorder_parameters import recorded_parameters
    from pm5dof_loop.graph import load_config
    from pm5dof_loop.simulation import simulate_scenario
    from pm5dof_plant.scenario import run_files
    from pm5dof_view.rebuild import rebuild

    bag = work / "template" / "bag"
    if bag.exists():
        import shutil

        shutil.rmtree(work / "template")
    info = {"scenario": "case2", "parameters": recorded_parameters(load_config(run_files("case2")))}
    simulate_scenario("case2", duration=TEMPLATE_SECONDS, recorder=LoopRecorder(bag, info))
    rebuild(bag, scene)
    return scene


def sample_offset(type_name: str, raw: bytes) -> int | None:
    """Where a message's ``sample`` field is in its bytes (found by encoding it with the sample moved on)."""
    from pm5dof_graph import codec

    try:
        values = codec.decode(type_name, raw)
    except codec.UnsupportedType:
        return None
    if "sample" not in values:
        return None
    moved = codec.encode(type_name, {**values, "sample": values["sample"] + 1})
    differ = [i for i, (a, b) in enumerate(zip(raw, moved, strict=True)) if a != b]
    return differ[0] if differ else None


def build(work: Path, seconds: float) -> Path:
    from pm5dof_bag.reader import read_run
    from pm5dof_bag.writer import BagWriter

    folder = work / f"bag_{seconds:g}s"
    if (folder / "metadata.yaml").exists() and "complete: 'true'" in (folder / "metadata.yaml").read_text():
        return folder
    if folder.exists():
        import shutil

        shutil.rmtree(folder)
    source = read_run(template(work), keep_raw=True)
    writer = BagWriter(folder)
    writer.custom_data.update({k: v if isinstance(v, str) else json.dumps(v) for k, v in source.custom_data.items()})
    messages = []
    for topic, data in source.topics.items():
        offsets = {}
        writer.add_topic(topic, data.type_name, [{"history": "keep_last", "depth": 10}])
        for stamp, receive, raw in zip(data.stamps.tolist(), data.receive_times.tolist(), data.raw, strict=True):
            if data.type_name not in offsets:
                offsets[data.type_name] = sample_offset(data.type_name, raw)
            messages.append((receive, topic, stamp, bytes(raw), offsets[data.type_name]))
    messages.sort(key=lambda m: m[0])
    period = int(TEMPLATE_SECONDS * 1e9)
    wall = messages[-1][0] - messages[0][0] + 1_000_000
    samples = int(round(TEMPLATE_SECONDS * 1000))
    for repeat in range(int(round(seconds / TEMPLATE_SECONDS))):
        for receive, topic, stamp, raw, at in messages:
            data = bytearray(raw)
            moved = stamp + repeat * period
            stamp_at = 8 if topic.endswith("/scene") else 4
            struct.pack_into("<iI", data, stamp_at, *divmod(moved, 1_000_000_000))
            if at is not None:
                (k,) = struct.unpack_from("<I", data, at)
                struct.pack_into("<I", data, at, k + repeat * samples)
            writer.write(topic, bytes(data), receive + repeat * wall, moved)
    writer.custom_data["status"] = "finished"
    writer.close(complete=True)
    return folder


MEASURE = r"""
import json, resource, sys, time
from pathlib import Path
what, bag = sys.argv[1], Path(sys.argv[2])
mcap = next(bag.glob("*.mcap"))
start = time.perf_counter()
if what == "read":
    with open(mcap, "rb") as stream:
        while stream.read(16 << 20):
            pass
elif what == "decompress":
    import struct
    from pm5dof_bag.columns import CHUNK, decompress
    with open(mcap, "rb") as stream:
        stream.read(8)
        while True:
            head = stream.read(9)
            if len(head) < 9:
                break
            opcode, length = struct.unpack("<BQ", head)
            body = stream.read(length)
            if opcode == CHUNK:
                decompress(body)
            if opcode == 0x02:
                break
elif what == "summarise":
    from pm5dof_bag.streaming import summarise
    result = summarise(bag)
elif what == "before":
    sys.path.insert(0, str(Path(sys.argv[3]) / "tests" / "bag"))
    from message_reader import read_run
    from pm5dof_bag.metrics import summary
    result = summary(read_run(bag))
seconds = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(what: str, bag: Path) -> dict:
    output = subprocess.run([sys.executable, "-c", MEASURE, what, str(bag), str(ROOT)], capture_output=True,
                            text=True, check=True).stdout
    return json.loads(output.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, nargs="+", default=[60, 600, 3600])
    parser.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "pm5dof-analysis-scaling")
    parser.add_argument("--old-up-to", type=float, default=240)
    args = parser.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    print("| run (s) | samples | bag (MB) | measurement | wall (s) | peak memory (MB) | us a sample | "
          "summarise / decompress |")
    print("|---|---|---|---|---|---|---|---|")
    for seconds in args.seconds:
        bag = build(args.work, seconds)
        size = sum(f.stat().st_size for f in bag.glob("*.mcap")) / 1e6
        samples = int(round(seconds * 1000))
        results = {what: measure(what, bag) for what in ("read", "decompress", "summarise")}
        if seconds <= args.old_up_to:
            results["before"] = measure("before", bag)
        ratio = results["summarise"]["seconds"] / results["decompress"]["seconds"]
        for what, figures in results.items():
            print(f"| {seconds:g} | {samples} | {size:.0f} | {what} | {figures['seconds']:.2f} | "
                  f"{figures['peak_mb']:.0f} | {1e6 * figures['seconds'] / samples:.2f} | "
                  f"{f'{ratio:.2f}' if what == 'summarise' else ''} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
