"""The parameter daemon of a run: one rclpy node kept alive beside the graph, so that ``scripts/pm5dof-param``
answers a running graph in a fraction of a second.

``ros2 param`` keeps the ros2 daemon for the same reason: a call's cost is rclpy's start-up, DDS discovery of
the graph and the wait for the node's parameter service, and a daemon pays them once per run instead of once per
call. The launcher starts this beside the nodes (``python -m pm5dof_bringup.param_daemon RUN_FOLDER``, log in
``logs/param_daemon.log``) and stops it with them. It listens on ``<run>/param.sock``, a UNIX socket in the run's
folder, for one request per connection (a JSON line: the command's arguments) and answers with what the command
prints and its exit code; ``pm5dof-param`` uses it when the socket answers and does the work itself otherwise.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import socket
import sys
from pathlib import Path

from .param import TIMEOUT, GraphParameters, ParamError, parse_args, read_line, run_address, run_command, socket_path


def request_words(request: bytes) -> list[str]:
    """The command's arguments a request carries (``{"argv": [word, ...]}``), or ValueError saying what it is."""
    try:
        argv = json.loads(request)["argv"]
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise ValueError(f'not a JSON line {{"argv": [words]}}: {exc}') from None
    if not isinstance(argv, list) or not all(isinstance(word, str) for word in argv):
        raise ValueError(f"argv is {argv!r}, not a list of words")
    return argv


def answer(request: bytes, graph) -> dict:
    """What the command prints for the request's arguments, and its exit code (2 for a request that is not one,
    or arguments argparse refuses, with its reason)."""
    try:
        argv = request_words(request)
    except ValueError as exc:
        return {"stdout": "", "stderr": f"pm5dof-param daemon: a bad request ({exc})\n", "code": 2}
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = run_command(parse_args(argv), graph)
        except ParamError as exc:
            print(str(exc), file=sys.stderr)
            code = 1
        except SystemExit as exc:  # argparse's help or refusal (the client checks them first), its reason said
            code = exc.code
    return {"stdout": out.getvalue(), "stderr": err.getvalue(), "code": code}


def serve(folder: Path, timeout: float = TIMEOUT) -> int:
    address = run_address(folder)
    graph = GraphParameters(address, timeout)  # discovery starts now, in rclpy's threads, while we wait
    path = socket_path(folder)
    path.unlink(missing_ok=True)
    stop = {"flag": False}

    def on_signal(_number, _frame):
        stop["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        mask = os.umask(0o177)  # the socket is the owner's alone (0600) from its creation
        try:
            server.bind(str(path))
        finally:
            os.umask(mask)
        server.listen(8)
        server.settimeout(0.2)
        print(f"pm5dof-param daemon: listening on {path} (ROS domain {address['domain']})", flush=True)
        while not stop["flag"]:
            try:
                connection, _ = server.accept()
            except TimeoutError:
                continue
            with connection:
                connection.settimeout(timeout + 5.0)
                try:
                    request = read_line(connection)
                    reply = answer(request, graph)
                    connection.sendall(json.dumps(reply).encode() + b"\n")
                except OSError as exc:  # a client that went away: the next one is served
                    print(f"pm5dof-param daemon: a client went away ({exc})", flush=True)
                    continue
                print(f"pm5dof-param daemon: {said(request)} -> exit {reply['code']}", flush=True)
    finally:
        server.close()
        path.unlink(missing_ok=True)
        graph.close()
    return 0


def said(request: bytes) -> str:
    """A request as the log says it: the command's arguments, or that it was not a request."""
    try:
        return " ".join(request_words(request))
    except ValueError:
        return "a bad request"


if __name__ == "__main__":
    sys.exit(serve(Path(sys.argv[1])))
