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
def test_the_setup_counts_the_pinned_packages_pip_collects_against_their_total_and_names_the_others():
    """The set-up printed '[setup] pip 230/229' (a total of the pinned lines, a count of everything collected),
    then 'pip: 230 packages pinned' followed by 'pip 231: ...' (a build dependency counted on). It counts each
    pinned package once against the pinned total, whatever the spelling pip gives it (case, '.', '_', extras),
    and names a package it does not pin as such, uncounted."""
    script = (ROOT / "scripts" / "setup.sh").read_text()
    program = re.search(r"awk -v total=\"\$TOTAL\" -v pinned=\"\$PINNED\" '\n(.*?)'\n", script, re.DOTALL).group(1)
    pinned = " ".join(f"package-{i}" for i in range(230))
    pip = ("".join(f"Collecting package_{i}==1.0\n" for i in range(229)) + "Collecting setuptools>=40.8.0\n"
           + "Collecting Package.229[extra]==1.0 (from -r requirements.txt (line 9))\n"
           + "Collecting package_3==1.0\n" + "Successfully installed ...\n")
    shown = subprocess.run(["awk", "-v", "total=230", "-v", f"pinned={pinned}", program], input=pip,
                           capture_output=True, text=True, timeout=30).stdout
    lines = shown.splitlines()
    assert lines[0] == "[setup] pip 1/230: package_0==1.0" and lines[228] == "[setup] pip 229/230: package_228==1.0"
    assert lines[229] == "[setup] pip: setuptools>=40.8.0 (a dependency not pinned in constraints.txt)"
    assert lines[230] == "[setup] pip 230/230: Package.229[extra]==1.0"
    assert lines[231] == "[setup] pip 230/230: package_3==1.0"  # collected again: not counted twice
    assert lines[-1] == "[setup] pip: installed"
    assert max(int(count) for count, _ in re.findall(r"pip (\d+)/(\d+)", shown)) == 230
    pinned = sum(1 for line in (ROOT / "constraints.txt").read_text().splitlines() if "==" in line)
    assert 'log "pip: $TOTAL packages pinned in constraints.txt"' in script and pinned > 100


def test_every_package_pip_installed_is_pinned_in_constraints_at_its_version():
    """constraints.txt says it holds every package of .venv/: each distribution pip installed there (a
    ``*.dist-info`` of site-packages; pip itself, which the venv brings, aside) is pinned at the version installed,
    so that the set-up's count of the pinned packages is the count of what it installs."""
    import glob
    import sys

    def normal(name: str) -> str:
        return re.sub(r"[-_.]+", "-", name).lower()

    pins = dict(line.strip().split("==") for line in (ROOT / "constraints.txt").read_text().splitlines()
                if "==" in line)
    pins = {normal(name): version for name, version in pins.items()}
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    installed = {}
    for info in glob.glob(str(ROOT / ".venv" / "lib" / version / "site-packages" / "*.dist-info")):
        name, _, release = Path(info).name.removesuffix(".dist-info").rpartition("-")
        installed[normal(name)] = release
    installed.pop("pip", None)
    assert len(installed) > 100  # the reading found the environment
    assert {name: release for name, release in installed.items() if pins.get(name) != release} == {}
