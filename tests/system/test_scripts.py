"""The shell scripts as a user runs them: what scripts/test.sh runs, what scripts/setup.sh says."""
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def collected(*arguments, cwd) -> list[str]:
    """The test ids scripts/test.sh collects for ``arguments`` (pytest's --collect-only), run from ``cwd``."""
    result = subprocess.run(["bash", str(ROOT / "scripts" / "test.sh"), *arguments, "--collect-only", "-q"],
                            capture_output=True, text=True, timeout=300, cwd=cwd)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    return [line for line in result.stdout.splitlines() if "::" in line]


@pytest.mark.slow
def test_test_sh_passes_paths_node_ids_and_options_through_and_fast_runs_the_unit_tier(tmp_path):
    """Issue 35: scripts/test.sh tests/plant/test_model.py ran the whole suite. A path (relative to where the
    command is given, or absolute), a node id and options reach pytest as given; no path is the whole suite;
    --fast is the unit tier only."""
    one = collected("tests/plant/test_model.py", cwd=ROOT)
    assert one and all(test.startswith("tests/plant/test_model.py::") for test in one)
    assert collected(str(ROOT / "tests" / "plant" / "test_model.py"), cwd=tmp_path) == one  # from elsewhere
    node = one[0].split("[")[0]
    assert collected(node, cwd=ROOT) == [test for test in one if test.split("[")[0] == node]
    chosen = collected("tests/plant", "-k", "energy", cwd=ROOT)
    assert chosen and all(test.startswith("tests/plant/") and "energy" in test for test in chosen)
    everything = collected(cwd=tmp_path)
    fast = collected("--fast", cwd=ROOT)
    assert set(one) < set(fast) < set(everything)
    graph = [test for test in everything if test.startswith("tests/system/test_graph.py::")]
    assert graph and not set(graph) & set(fast)  # the ROS tier is not in the fast one


@pytest.mark.slow
def test_the_setup_counts_the_packages_pip_collects_without_a_total_it_cannot_know():
    """Issue 35: the set-up printed '[setup] pip 230/229', the total counting only the pinned lines. It counts
    what pip collects and says the pinned number once, as what it is."""
    script = (ROOT / "scripts" / "setup.sh").read_text()
    program = re.search(r"awk '\n(.*?)'\n", script, re.DOTALL).group(1)
    pip = "".join(f"Collecting package{i}==1.0\n" for i in range(230)) + "Successfully installed ...\n"
    shown = subprocess.run(["awk", program], input=pip, capture_output=True, text=True, timeout=30).stdout
    lines = shown.splitlines()
    assert lines[0] == "[setup] pip 1: package0==1.0" and lines[229] == "[setup] pip 230: package229==1.0"
    assert lines[-1] == "[setup] pip: installed" and not re.search(r"pip \d+/\d+", shown)
    pinned = sum(1 for line in (ROOT / "constraints.txt").read_text().splitlines() if "==" in line)
    assert 'log "pip: $TOTAL packages pinned in constraints.txt' in script and pinned > 100
