#!/usr/bin/env python3
"""What the 3D scene and the live view cost the lockstep loop (issue 33).

Runs scripts/run.sh's launcher (separate processes, lockstep, computed torque, case 2), interleaved in one
session, in six configurations:
    --no-scene | default (the scene node) | --view, no client | --view, a client reading the topics of the
    shipped layout | --view, a client reading every topic | --view, a client that subscribes to every topic and
    never reads
    python benchmarks/view_cost.py [--duration 10] [--repeat 3]
Prints a markdown table of medians (min-max) of the real-time factor (the launcher's summary.json), each
configuration's ratio to --no-scene's in the same session, the CPU seconds of the scene and bridge processes
(their exit lines), what the reading client received, and whether every bag was complete.
"""
import argparse
import json
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from view.foxglove_client import FoxgloveClient, stalled_client  # noqa: E402 - the tests' own client of the protocol

CONFIGS = [("no scene (--no-scene)", ["--no-scene"], None), ("scene (default)", [], None),
           ("scene + --view, no client", ["--view"], None),
           ("scene + --view, a client reading the layout's topics", ["--view"], "layout"),
           ("scene + --view, a client reading every topic", ["--view"], "read"),
           ("scene + --view, a client stalled on every topic", ["--view"], "stall")]


def layout_topics() -> set:
    """The topics config/foxglove/pm5dof.json's panels read (what Foxglove with the shipped layout subscribes to)."""
    text = (ROOT / "config" / "foxglove" / "pm5dof.json").read_text()
    return {word.split(".")[0] for word in re.findall(r'"(/pm5dof/[^"]+)"', text)}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def client_thread(port: int, kind: str, log: Path, stop: threading.Event, received: dict) -> None:
    while not stop.is_set() and "bridge: serving" not in (log.read_text() if log.exists() else ""):
        time.sleep(0.05)
    if stop.is_set():
        return
    url = f"ws://127.0.0.1:{port}"
    if kind == "stall":
        stalled_client(url)
        stop.wait()
        return
    client = FoxgloveClient(url)
    client.until(lambda: len(client.channels) >= 10, timeout=30)
    client.subscribe(sorted(layout_topics()) if kind == "layout" else client.channels)
    while not stop.is_set():
        try:
            client.receive(timeout=0.2)
        except Exception:  # noqa: BLE001 - the bridge closes the connection at the run's end
            break
    received["messages"] = len(client.messages)


def one_run(out: Path, extra: list, client: str | None, args) -> dict:
    port = free_port()
    view = ["--view-port", str(port)] if "--view" in extra else []
    command = [sys.executable, "-m", "pm5dof_bringup.launch", "--quiet", "--out", str(out), "--duration",
               str(args.duration), "--controller", "computed_torque", "--case", "2", *extra, *view]
    stop, received = threading.Event(), {}
    thread = None
    if client:
        thread = threading.Thread(target=client_thread, args=(port, client, out / "logs" / "bridge.log", stop,
                                                              received), daemon=True)
        thread.start()
    process = subprocess.run(command, capture_output=True, text=True)
    stop.set()
    if thread:
        thread.join(timeout=10)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    cpu = {}
    for name in ("scene", "bridge"):
        log = out / "logs" / f"{name}.log"
        found = re.findall(r"exit -?\d+, cpu ([\d.]+) s", log.read_text()) if log.exists() else []
        cpu[name] = float(found[-1]) if found else None
    return {"exit": process.returncode, "rtf": summary["real_time_factor"] if summary else 0.0,
            "complete": bool(summary) and not summary.get("partial", True), "cpu": cpu,
            "received": received.get("messages")}


def spread(values, fmt="{:.2f}"):
    return f"{fmt.format(statistics.median(values))} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    results = {}
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        for round_ in range(args.repeat):  # interleaved: drift of the machine hits every configuration
            for index, (_, extra, client) in enumerate(CONFIGS):
                results.setdefault(index, []).append(one_run(Path(folder) / f"{round_}_{index}", extra, client,
                                                             args))
    base = statistics.median(r["rtf"] for r in results[0])
    print(f"separate processes, lockstep, computed torque, case 2, {args.duration:g} s simulated, {args.repeat} "
          f"runs each, median (min-max); {(time.monotonic() - started) / 60:.1f} min\n")
    print("| configuration | real-time factor | / no scene | scene CPU (s) | bridge CPU (s) | client received | "
          "bags complete |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for index, (name, _, _) in enumerate(CONFIGS):
        runs = results[index]
        rtf = [r["rtf"] for r in runs]
        cpu = {key: [r["cpu"][key] for r in runs if r["cpu"][key] is not None] for key in ("scene", "bridge")}
        got = [r["received"] for r in runs if r["received"] is not None]
        cells = [spread(cpu[key], "{:.1f}") if cpu[key] else "-" for key in ("scene", "bridge")]
        cells.append(f"{statistics.median(got):.0f} messages" if got else "-")
        complete = sum(r["complete"] and r["exit"] == 0 for r in runs)
        print(f"| {name} | {spread(rtf)} | {statistics.median(rtf) / base:.2f} | {' | '.join(cells)} | "
              f"{complete}/{len(runs)} |")
    print("\n" + json.dumps({CONFIGS[k][0]: v for k, v in results.items()}))


if __name__ == "__main__":
    main()
