"""The design card's boundaries: who may import zenoh, pymunk and rerun."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("agents", "world", "bus", "schemas", "deploy")


def importers(module: str) -> set[str]:
    pattern = re.compile(rf"^\s*(import {module}\b|from {module}\b)", re.MULTILINE)
    return {
        str(path.relative_to(ROOT))
        for package in PACKAGES
        for path in (ROOT / package).rglob("*.py")
        if pattern.search(path.read_text())
    }


def test_only_bus_imports_zenoh():
    assert {p for p in importers("zenoh") if not p.startswith("bus/")} == set()


def test_only_world_imports_pymunk():
    assert {p for p in importers("pymunk") if not p.startswith("world/")} == set()


@pytest.mark.timeout(60)
def test_a_robot_process_imports_neither_rerun_nor_pymunk():
    probe = (
        "import sys, deploy.cli, deploy.commands, deploy.processes, agents.node, bus.session;"
        "print(sorted(m for m in ('rerun', 'pymunk', 'matplotlib', 'world') if m in sys.modules))"
    )
    completed = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=50, cwd=ROOT
    )
    assert completed.stdout.strip() == "[]", completed.stderr


@pytest.mark.timeout(60)
def test_robots_start_through_the_lean_entry_that_leaves_openssl_out():
    from deploy.launch import cli_command

    assert cli_command("robot", "--id", "f1", log_level="INFO")[1:3] == ["-m", "agents"]
    assert cli_command("world", log_level="INFO")[1:3] == ["-m", "deploy.cli"]
    probe = (
        "import runpy, sys\n"
        "sys.argv = ['agents', 'robot', '--help']\n"
        "try:\n"
        "    runpy.run_module('agents', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "import deploy.processes, agents.node, bus.session, hashlib, hmac\n"
        "hashlib.sha256(b'still works').hexdigest()\n"
        "print(sys.modules.get('_hashlib'), 'pydantic' in sys.modules)\n"
    )
    completed = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=50, cwd=ROOT
    )
    assert completed.stdout.strip().splitlines()[-1] == "None True", completed.stderr
