#!/usr/bin/env bash
# Run the whole pm5dof test suite (set-up first, so a fresh clone needs only this command).
#   scripts/test.sh                 every test
#   scripts/test.sh -k energy       pytest arguments pass through
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/_env.sh
exec python -m pytest tests "$@"
