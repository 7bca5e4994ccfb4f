"""The conformance kit, on the example outside robot (zenoh and the standard library only)."""

import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import talkbots

pytestmark = pytest.mark.integration

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "outside_follower.py"
OUTSIDE = [
    sys.executable,
    str(EXAMPLE),
    "--run",
    "{run}",
    "--id",
    "{id}",
    "--connect",
    "{endpoint}",
]
FAULTS = ["--radio-drop", "0.2", "--radio-burst", "0.05,0.3", "--radio-late", "0.05"]
FAULTS += ["--radio-corrupt", "0.05", "--radio-duplicate", "0.1", "--radio-reorder", "0.3"]


def conformance(tmp_path: Path, *flags: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        talkbots("conformance", "--runs-dir", str(tmp_path / "runs"), *flags, "--", *OUTSIDE),
        capture_output=True,
        text=True,
        timeout=150,
    )


@pytest.mark.timeout(180)
def test_the_example_follower_passes_the_kit_on_a_faulty_radio(tmp_path):
    kit = conformance(tmp_path, "--robots", "3", "--words", "3", "--iterations", "50", *FAULTS)
    assert kit.returncode == 0, kit.stdout + kit.stderr
    assert kit.stdout.splitlines()[-1] == "8 passed, 0 failed", kit.stdout
    assert "PASS records equal to --in-process" in kit.stdout


@pytest.mark.timeout(180)
def test_a_robot_that_learns_otherwise_fails_the_records_rule(tmp_path):
    """The example learns with IE whatever the game says: under Thompson sampling its choices
    are not the game's, and the kit says so."""
    kit = conformance(tmp_path, "--robots", "2", "--iterations", "30", "--learner", "thompson")
    said = kit.stdout + kit.stderr
    assert kit.returncode == 1, said
    assert "FAIL records equal to --in-process" in kit.stdout, said
    assert kit.stdout.splitlines()[-1] == "7 passed, 1 failed", said
