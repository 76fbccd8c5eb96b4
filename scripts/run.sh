#!/usr/bin/env bash
# The main job of pm5dof (set-up first, so a fresh clone needs only this command).
# Until the node graph lands, a short model demo: the section 5.3 trajectory under each controller.
#   scripts/run.sh [--case 1|2] [--duration S] [--omega W]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
scripts/setup.sh
set +u
# shellcheck disable=SC1091
source .venv/bin/activate
# shellcheck disable=SC1091
source install/setup.bash
set -u
exec python -m pm5dof_control.demo "$@"
