"""pm5dof-job: send a job to a running machine (a run of ``scripts/run.sh --signal hold``), as ``ros2 action
send_goal`` does, showing its progress.

    scripts/pm5dof-job send FILE [--run RUN_FOLDER] [--name NAME] [--set KEY=VALUE ...] [--cancel-after S]
                                 [--timeout S]

FILE is a part program (.ngc, .nc, .gcode, .tap) or a tool path of waypoints (.csv, .yaml); ``--set`` gives the
signal's parameters for this job (``--set feed=0.03 --set corner_tolerance=0.0005``: the kind's own, as in a params
file's ``signal:`` section). The job is planned and checked by the run's trajectory node: refused, it prints the
reason and exits 2, the machine not disturbed; accepted, it runs when the jobs before it are over, and the command
prints its progress (the share of its cycle time, the tracking error the machine measures, the move) until its
result: the cycle time, the RMS and largest error. ``--cancel-after S`` cancels it S seconds (wall time) after it is
accepted: the tool comes to rest on its path. Ctrl-C cancels it too. Exit codes: 0 completed, 1 canceled or
aborted (or no run to talk to), 2 refused.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .param import ParamError, launcher_alive, newest_run, run_address

OUTCOME_WORDS = {0: "completed", 1: "canceled", 2: "refused", 3: "aborted"}
EXIT = {0: 0, 1: 1, 2: 2, 3: 1}


def settings_yaml(pairs: list[str]) -> str:
    """``KEY=VALUE`` pairs as a YAML mapping (each VALUE read as YAML: ``0.03``, ``[0, 0, 0.01, 0, 0]``)."""
    import yaml

    mapping = {}
    for pair in pairs:
        key, equals, value = pair.partition("=")
        if not equals or not key.strip():
            raise ParamError(f"--set {pair!r}: expected KEY=VALUE (e.g. --set feed=0.03)", code=2)
        mapping[key.strip()] = yaml.safe_load(value)
    return yaml.safe_dump(mapping, default_flow_style=True).strip() if mapping else ""


def send(args) -> int:
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.node import Node

    from pm5dof_graph.topics import JOB_ACTION
    from pm5dof_msgs.action import Job
    from pm5dof_trajectory.jobs import JobError, JobRequest

    try:
        request = JobRequest.of_file(args.file, args.name or "", settings_yaml(args.set))
    except JobError as exc:
        raise ParamError(str(exc), code=2) from None
    folder = Path(args.run) if args.run else newest_run(Path("runs"))
    address = run_address(folder)
    if launcher_alive(address["pid"]) is False:
        raise ParamError(f"the run of {folder} is not running (its launcher has ended): start one with "
                         f"scripts/run.sh --signal hold --duration 600")
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=address["domain"])
    node = Node("pm5dof_job", namespace=address["namespace"], context=context, enable_rosout=False)
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = ActionClient(node, Job, JOB_ACTION[0])
    try:
        if not client.wait_for_server(timeout_sec=args.timeout):
            raise ParamError(f"no job server at {address['namespace']}/{JOB_ACTION[0]} in ROS domain "
                             f"{address['domain']} within {args.timeout:g} s: a run takes jobs when its signal "
                             f"is hold (scripts/run.sh --signal hold --duration 600)")
        goal = Job.Goal(name=request.name, program=request.program, format=request.format, source=request.source,
                        settings=request.settings)
        last = [0.0]

        def on_feedback(message):
            feedback = message.feedback
            now = time.monotonic()
            if now - last[0] >= args.every:
                last[0] = now
                print(f"job {request.name}: {feedback.progress:6.1%} of its cycle, t = {feedback.elapsed:.2f} s, "
                      f"error {feedback.position_error * 1e3:.4f} mm (RMS {feedback.rms_error * 1e3:.4f}), "
                      f"{feedback.move or '-'}" + (f"; {feedback.queued} queued behind it" if feedback.queued else ""),
                      flush=True)

        sent = client.send_goal_async(goal, feedback_callback=on_feedback)
        executor.spin_until_future_complete(sent, timeout_sec=args.timeout)
        if not sent.done():
            raise ParamError(f"the job server did not answer within {args.timeout:g} s")
        handle = sent.result()
        if not handle.accepted:
            raise ParamError("the job server did not take the job", code=2)
        print(f"job {request.name}: sent ({Path(args.file).name}); waiting for the jobs before it, then running",
              flush=True)
        result_future = handle.get_result_async()
        cancel_at = time.monotonic() + args.cancel_after if args.cancel_after is not None else None
        try:
            while not result_future.done():
                executor.spin_until_future_complete(result_future, timeout_sec=0.1)
                if cancel_at is not None and time.monotonic() >= cancel_at:
                    cancel_at = None
                    print(f"job {request.name}: canceling", flush=True)
                    handle.cancel_goal_async()
                if launcher_alive(address["pid"]) is False and not result_future.done():
                    executor.spin_until_future_complete(result_future, timeout_sec=2.0)
                    if not result_future.done():
                        raise ParamError(f"the run of {folder} ended before the job's result came")
        except KeyboardInterrupt:
            print(f"job {request.name}: canceling (Ctrl-C)", flush=True)
            cancel = handle.cancel_goal_async()
            executor.spin_until_future_complete(cancel, timeout_sec=5.0)
            executor.spin_until_future_complete(result_future, timeout_sec=30.0)
            if not result_future.done():
                return 1
        result = result_future.result().result
        outcome = OUTCOME_WORDS.get(result.outcome, str(result.outcome))
        if result.outcome == 2:
            print(f"job {request.name}: refused: {result.message}", file=sys.stderr, flush=True)
        else:
            print(f"job {request.name}: {outcome}: {result.message}", flush=True)
            if result.samples == 0:  # it never ran (aborted while queued)
                return EXIT.get(result.outcome, 1)
            ran = "" if abs(result.elapsed - result.cycle_time) < 5e-4 else f", ran {result.elapsed:.3f} s"
            print(f"job {request.name}: cycle time {result.cycle_time:.3f} s planned{ran}, from sample "
                  f"{result.start_sample}; RMS error {result.rms_error * 1e3:.4f} mm, max {result.max_error * 1e3:.4f}"
                  f" mm over {result.samples} samples", flush=True)
        return EXIT.get(result.outcome, 1)
    finally:
        client.destroy()
        node.destroy_node()
        rclpy.shutdown(context=context)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="pm5dof-job", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    sending = commands.add_parser("send", help="send a job (a part program or a tool path) and follow it")
    sending.add_argument("file")
    sending.add_argument("--run", help="the run's folder (default: the newest of runs/)")
    sending.add_argument("--name", help="the job's name (default: the file's stem)")
    sending.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                         help="a signal parameter for this job (repeatable)")
    sending.add_argument("--cancel-after", type=float, metavar="S", help="cancel it S seconds after it is sent")
    sending.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the job server")
    sending.add_argument("--every", type=float, default=0.5, help="seconds between progress lines")
    args = parser.parse_args(argv)
    try:
        return send(args)
    except ParamError as exc:
        print(f"pm5dof-job: {exc}", file=sys.stderr)
        return exc.code


if __name__ == "__main__":
    sys.exit(main())
