#!/usr/bin/env python3
"""Phase 3 (full-batch Levenberg-Marquardt, plain least squares) with CG's products in float64 and in float32,
side by side from the same weights for the same minutes each: steps taken and loss bought.

    python src/pm5dof_fk_training/benchmarks/fk_cg_precision.py [--model FILE] [--minutes 2] [--threads 2]

Starts from a model file's weights (default: the shipped network) and its recipe's data, CG <= 100, an
8,000-sample preconditioner refreshed every 20 steps (the shipped recipe's settings).
"""
import argparse
import copy
import warnings
from pathlib import Path

from pm5dof_fk_training.training import Trainer
from pm5dof_plant import Mechanism


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=Path, help="model file to start from (default: the shipped one)")
    parser.add_argument("--minutes", type=float, default=2.0, help="minutes of phase 3 for each precision")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    warnings.filterwarnings("ignore", category=UserWarning)
    mechanism = Mechanism.from_config()
    trainer = Trainer.from_model_file(args.model, mechanism, args.threads)[0]
    start_state, start_loss = copy.deepcopy(trainer.state()), trainer.loss()
    print(f"phase 3 from {args.model or 'the shipped model'} (training loss {start_loss:.4e}), "
          f"{args.minutes:g} min each, {args.threads} threads\n")
    print("| CG products | steps | training loss | loss bought |")
    print("|---|---:|---:|---:|")
    for precision in ("float64", "float32"):
        trainer.load(copy.deepcopy(start_state))
        before = len(trainer.history)
        trainer.full_batch_levenberg_marquardt(60 * args.minutes, None, 8000, 20, 100, cg_precision=precision)
        loss = trainer.loss()
        print(f"| {precision} | {len(trainer.history) - before} | {loss:.4e} | {100 * (1 - loss / start_loss):.1f} % |")


if __name__ == "__main__":
    main()
