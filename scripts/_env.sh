# Sourced by the scripts: bring the set-up up to date, then enter the venv and the colcon workspace.
# (bash; expects ROOT to be the repository root)
"$ROOT/scripts/setup.sh"
set +u  # the activation scripts read unset variables
# shellcheck disable=SC1091
source "$ROOT/.venv/bin/activate"
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
set -u
