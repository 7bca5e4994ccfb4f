"""The design card's boundaries at run time: what a robot process loads. Who may import whom
is import-linter's (pyproject.toml, run by `make lint`)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(60)
def test_a_robot_process_imports_neither_rerun_nor_pymunk():
    probe = (
        "import sys, agents.process, agents.node, bus.session;"
        "print(sorted(m for m in ('rerun', 'pymunk', 'matplotlib', 'world', 'deploy') "
        "if m in sys.modules))"
    )
    completed = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=50, cwd=ROOT
    )
    assert completed.stdout.strip() == "[]", completed.stderr


@pytest.mark.timeout(60)
def test_robots_start_through_the_lean_entry_that_leaves_openssl_out(tmp_path):
    from deploy.launch import child_command
    from schemas.processes import RobotOptions, WorldOptions

    robot = RobotOptions(robot_id="f1", role="follower", run="r")
    world = WorldOptions(run="r", settings_path=tmp_path / "settings.json")
    assert child_command(robot, log_level="INFO")[1:3] == ["-m", "agents"]
    assert child_command(world, log_level="INFO")[1:3] == ["-m", "world"]
    probe = (
        "import runpy, sys\n"
        "sys.argv = ['agents', 'robot', '--help']\n"
        "try:\n"
        "    runpy.run_module('agents', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "import agents.process, agents.node, bus.session, hashlib, hmac\n"
        "hashlib.sha256(b'still works').hexdigest()\n"
        "print(sys.modules.get('_hashlib'), 'pydantic' in sys.modules, 'deploy' in sys.modules)\n"
    )
    completed = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=50, cwd=ROOT
    )
    assert completed.stdout.strip().splitlines()[-1] == "None True False", completed.stderr
