"""Studies beyond one run: a grid (or a list) of runs over controller, case, omega, seed, gains and model mismatch,
run on Dask, with the spread of the errors over seeds.

    scripts/pm5dof-study SPEC.yaml [--workers N] [--scheduler ADDRESS] [--out DIR] [--resume | --overwrite]
                                   [--layout plain|graph] [--bags] [--tls-ca FILE --tls-cert FILE --tls-key FILE]

Each point runs as the plain closed loop (pm5dof_loop.simulation: the graph's lockstep computation without
messaging, bit-identical to it) or, with --layout graph, as the recorded node graph (its bag under
DIR/points/<id>/run/). The spec's format: pm5dof_study.spec. DIR is runs/studies/<name> unless given, and a DIR
that holds a study already is refused: --resume runs only its points not done (after an interruption), --overwrite
starts it over. Results: DIR/points.csv, DIR/summary.json, the figures, and `scripts/pm5dof-analyze --study DIR`.
The shipped results are rebuilt with `--out results/studies/<name> --overwrite`. A scheduler at a tls:// address
is reached over Dask's TLS (``distributed.security.Security``: the CA that signed the scheduler's certificate,
this client's certificate and key, encryption required). Exit status: 0 all points done,
1 some failed, 2 a spec or option refused, 130 interrupted.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pm5dof_graph.params import ConfigError

from .runner import run_study
from .spec import LAYOUTS, SpecError, load_study


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="scripts/pm5dof-study", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("spec", type=Path, help="the study's YAML spec (studies/*.yaml)")
    parser.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler (tcp://host:8786) instead of a LocalCluster; DIR must be on "
                             "a file system its workers share")
    parser.add_argument("--tls-ca", type=Path, metavar="FILE",
                        help="--scheduler tls://...: the PEM certificate of the CA the scheduler's certificate is "
                             "signed by")
    parser.add_argument("--tls-cert", type=Path, metavar="FILE", help="--scheduler tls://...: this client's PEM "
                                                                      "certificate")
    parser.add_argument("--tls-key", type=Path, metavar="FILE", help="--scheduler tls://...: its PEM private key")
    parser.add_argument("--out", type=Path, help="output folder (default runs/studies/<spec name>)")
    again = parser.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="DIR holds this study already: run only the points it does not hold yet")
    again.add_argument("--overwrite", action="store_true",
                       help="DIR holds a study already: remove it and run every point again")
    parser.add_argument("--layout", choices=LAYOUTS, help="plain (default) or graph: the recorded node graph")
    parser.add_argument("--composed", action="store_true", help="graph layout: the five nodes in one process")
    parser.add_argument("--bags", action="store_true",
                        help="plain layout: write each point's bag too (DIR/points/<id>/bag; the graph layout always "
                             "keeps its run's)")
    parser.add_argument("--quiet", action="store_true", help="no progress")
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler:
        parser.error("--workers is for the LocalCluster; with --scheduler the scheduler's workers run the points")
    problem = tls_problem(args)
    if problem:
        parser.error(problem)
    return args


TLS_OPTIONS = ("tls_ca", "tls_cert", "tls_key")


def tls_problem(args) -> str | None:
    """What is wrong with the TLS options, or None: all three or none, with a tls:// scheduler alone, each a
    readable PEM file."""
    given = [name for name in TLS_OPTIONS if getattr(args, name) is not None]
    flags = ", ".join("--" + name.replace("_", "-") for name in TLS_OPTIONS)
    secure = bool(args.scheduler) and args.scheduler.startswith("tls://")
    if given and not secure:
        return f"{flags} are for a scheduler at a tls:// address (--scheduler tls://host:8786)"
    if secure and len(given) != len(TLS_OPTIONS):
        missing = [f"--{name.replace('_', '-')}" for name in TLS_OPTIONS if name not in given]
        return f"a scheduler at a tls:// address needs {flags}; missing: {', '.join(missing)}"
    for name in given:
        path = getattr(args, name)
        try:
            text = path.read_bytes().decode("ascii", errors="replace")
        except IsADirectoryError:
            return f"--{name.replace('_', '-')} {path}: a directory, not a PEM file"
        except OSError as exc:
            return f"--{name.replace('_', '-')} {path}: cannot be read ({exc.strerror})"
        if "-----BEGIN " not in text:
            return f"--{name.replace('_', '-')} {path}: not a PEM file (no '-----BEGIN ...' line)"
    return None


def security(args):
    """Dask's Security of the TLS options (None without them)."""
    if args.tls_ca is None:
        return None
    from distributed.security import Security

    return Security(tls_ca_file=str(args.tls_ca), tls_client_cert=str(args.tls_cert),
                    tls_client_key=str(args.tls_key), require_encryption=True)


def holds_a_study(out: Path) -> bool:
    return (out / "points").is_dir() or (out / "points.csv").exists() or (out / "summary.json").exists()


def claim_output(out: Path, resume: bool, overwrite: bool) -> str | None:
    """None when the study may write to ``out``, else why not. A folder that holds a study is used only with
    ``resume`` (its points are kept) or ``overwrite`` (it is removed first); any other non-empty folder never."""
    import shutil

    if out.exists() and not out.is_dir():
        return f"--out {out} is a file, not a folder"
    if not out.exists() or not any(out.iterdir()):
        return None
    if not holds_a_study(out):
        return f"--out {out} exists and holds something else than a study: choose another folder"
    if resume:
        return None
    if overwrite:
        shutil.rmtree(out)
        return None
    done = len(list((out / "points").glob("*/metrics.json")))
    return (f"{out} holds a study already ({done} points done): --resume to run only the points not done, "
            f"--overwrite to start it over, or choose another --out")


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        study = load_study(args.spec, layout=args.layout)
    except (SpecError, ConfigError) as exc:
        text = str(exc)  # a problem of the file itself names it already
        print(f"error: {text if text.startswith(str(args.spec)) else f'{args.spec}: {text}'}; nothing was run",
              file=sys.stderr)
        return 2
    out = args.out or Path("runs") / "studies" / study.name
    problem = claim_output(out, args.resume, args.overwrite)
    if problem:
        print(f"error: {problem}; nothing was run", file=sys.stderr)
        return 2
    try:
        outcome = run_study(study, out, workers=args.workers, scheduler=args.scheduler, composed=args.composed,
                            quiet=args.quiet, bags=args.bags, security=security(args))
    except (OSError, RuntimeError) as exc:  # no scheduler at the address, no worker joining it
        print(f"error: {exc}; the points done so far are kept in {out}", file=sys.stderr)
        return 2
    for pid, error in outcome.failed.items():
        print(f"failed {pid}: {error}", file=sys.stderr)
    total = len(study.points)
    done = outcome.skipped + outcome.done
    print(f"study {study.name}: {done} of {total} points done ({outcome.done} now, {outcome.skipped} before), "
          f"{len(outcome.failed)} failed, {outcome.seconds:.0f} s; results in {out} "
          f"(scripts/pm5dof-analyze --study {out})", file=sys.stderr)
    if outcome.interrupted:
        print(f"interrupted: run the same command with --resume to run the {total - done - len(outcome.failed)} "
              "points not done", file=sys.stderr)
        return 130
    return 1 if outcome.failed else 0


if __name__ == "__main__":
    sys.exit(main())
