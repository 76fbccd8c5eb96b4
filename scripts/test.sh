#!/usr/bin/env bash
# Run the pm5dof test suite (set-up first, so a fresh clone needs only this command).
#   scripts/test.sh                         every test (tests/, as CI runs it)
#   scripts/test.sh --fast                  the unit tier: every test that starts no process (tests/conftest.py)
#   scripts/test.sh tests/plant -k energy   paths, node ids and pytest options pass through as pytest takes them
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$ROOT/scripts/_env.sh"
arguments=()
for argument in "$@"; do
  path="${argument%%::*}"
  if [[ "$argument" == "--fast" ]]; then
    arguments+=(-m "not slow and not ros")
  elif [[ "$argument" != -* && -e "$path" ]]; then
    arguments+=("$(cd "$(dirname "$path")" && pwd)/$(basename "$path")${argument:${#path}}")  # a path, made absolute
  else
    arguments+=("$argument")
  fi
done
cd "$ROOT"  # the suite's pytest.ini; tests/ when no path is given
exec python -m pytest ${arguments[@]+"${arguments[@]}"}
