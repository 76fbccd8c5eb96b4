"""The README's commands run as written (issue 20 item 6): every ```bash block, in order, in one fresh folder (the
commands' relative paths, runs/ and the params file, are where a user types them), and the ```python block after
them; then what they left is checked. Not run: the test suite itself (this is part of it). The README's other
fenced blocks are usage and output, not commands; its inline benchmark commands are the figures' sources
(benchmarks/, docs/)."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
NOT_RUN = ("scripts/test.sh",)  # a line starting with one of these is left out


def fenced_blocks(text: str) -> list[tuple[str, str]]:
    return [(match.group(1), match.group(2)) for match in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.M | re.S)]


def as_script(block: str) -> str:
    lines = [line for line in block.splitlines() if not line.startswith(NOT_RUN)]
    body = "\n".join(lines)
    return "set -euo pipefail\n" + re.sub(r"(?<![\w/.-])scripts/", f"{ROOT}/scripts/", body) + "\n"


def test_readme_is_for_users():
    text = README.read_text()
    assert len(text) <= 15_000, f"README.md has {len(text)} characters"
    first = "\n".join(text.splitlines()[:100])
    for needle in ("scripts/run.sh", "--controller pd", "--switch", "pm5dof-param set", "pm5dof-analyze"):
        assert needle in first, f"{needle!r} is not in the README's first 100 lines"
    for target in re.findall(r"\]\(([^)#]+)\)", text):  # every linked page and figure exists
        assert (ROOT / target).exists(), f"README links to {target}, which does not exist"


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    folder = tmp_path_factory.mktemp("readme")
    blocks = fenced_blocks(README.read_text())
    outputs = []
    for language, block in blocks:
        if language == "bash":
            result = subprocess.run(["bash", "-c", as_script(block)], cwd=folder, capture_output=True, text=True,
                                    timeout=900)
        elif language == "python":
            result = subprocess.run([sys.executable, "-c", block], cwd=folder, capture_output=True, text=True,
                                    timeout=300)
        else:
            continue
        assert result.returncode == 0, f"README block failed (exit {result.returncode}):\n{block}\n" \
                                       f"--- stdout\n{result.stdout[-3000:]}\n--- stderr\n{result.stderr[-3000:]}"
        outputs.append(result)
    return folder, blocks, outputs


def summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_every_readme_command_runs_as_written(ran):
    folder, blocks, outputs = ran
    assert sum(language in ("bash", "python") for language, _ in blocks) == len(outputs) >= 5
    default = [path for path in (folder / "runs").glob("*_computed_torque_case2") if path.is_dir()]
    assert len(default) == 1 and summary(default[0])["samples"] == 10_000  # scripts/run.sh as it comes
    assert summary(folder / "runs" / "pd")["controller_switches"] == [[0, "pd"]]
    assert summary(folder / "runs" / "switched")["controller_switches"] == [
        [0, "pd"], [1000, "feedforward"], [1500, "computed_torque"]]
    live = summary(folder / "runs" / "live")["controller_switches"]
    assert [law for _, law in live] == ["pd", "feedforward"] and 0 < live[1][0] < 20_000
    assert {path.name for path in (folder / "runs" / "plots").glob("*.png")} >= {"tracking.png", "forces.png"}
    assert len(json.loads((folder / "runs" / "metrics.json").read_text())["runs"]) == 2
    assert list((folder / "runs" / "csv").iterdir())
    heavier = json.loads((folder / "runs" / "heavier" / "run.json").read_text())["parameters"]
    assert heavier["plant"]["mechanism.m3"] == 18.0 and heavier["controller"]["kp"] == 15000.0


def test_readme_output_is_what_a_run_prints(ran):
    """The quick start's sample output has the lines a run prints, in that order, the set-up's and the pre-flight
    check's included (issue 35: the README left them out)."""
    folder, blocks, outputs = ran
    shown = [block for language, block in blocks if not language and "\npm5dof run:" in "\n" + block][0]
    assert shown.startswith("[setup] ") and "\npre-flight: " in shown
    printed = " ".join((outputs[0].stdout + outputs[0].stderr).split())  # spacing aside (stderr before stdout)
    position = 0
    for line in shown.splitlines():
        head = " ".join((line.split(":")[0] if ":" in line else " ".join(line.split()[:2])).split())
        if line.startswith("t="):  # a progress line every 5 s of wall time: how many, and where, is the machine's
            continue
        if head and head != "...":
            found = printed.find(head, position if line.startswith(("[setup]", "pre-flight", "pm5dof run")) else 0)
            assert found >= 0, f"the README shows {line!r}; a run prints nothing like it"
            position = found
