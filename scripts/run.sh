#!/usr/bin/env bash
# The main job of pm5dof: one run of the node graph (five processes over DDS), recorded to an MCAP bag.
# Set-up first, so a fresh clone needs only this command.
#   scripts/run.sh [--controller pd|feedforward|computed_torque] [--case 1|2] [--duration S] [--omega W]
#                  [--mode lockstep|realtime] [--fk dnn|newton|hybrid] [--seed N] [--params-file FILE ...] [--out DIR]
#   scripts/run.sh --help
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# (no cd: --out, --params-file and the default runs/ folder are relative to where the command is given)
# shellcheck disable=SC1091
source "$ROOT/scripts/_env.sh"
exec python -m pm5dof_bringup.launch "$@"
