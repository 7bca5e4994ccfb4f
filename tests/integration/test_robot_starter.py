"""The robot starter (agents/starter.py, deploy/launch/starter.py): robots forked from one
process that imported their code, handed back as processes a launcher can poll, wait for and
signal by PID, with the exit codes they would have had on their own."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from deploy.launch.children import start_process
from deploy.launch.starter import ForkedProcess, RobotStarter
from tests.helpers import command_of, kill_quietly

ROBOT = [sys.executable, "-m", "agents", "--log-level", "INFO", "robot"]
#: A robot that waits for a world that never comes, long enough to be signalled.
WAITING = [*ROBOT, "--id", "f1", "--role", "follower", "--run", "nobody", "--start-timeout", "60"]


@pytest.fixture
def starter(tmp_path):
    starter = RobotStarter(tmp_path / "robot-starter.log")
    yield starter
    starter.close()


def forked(starter: RobotStarter, command: list[str], log: Path) -> ForkedProcess:
    process = starter.fork(command, log, append=False)
    assert isinstance(process, ForkedProcess), (log.parent / "robot-starter.log").read_text()
    return process


@pytest.mark.timeout(60)
def test_a_forked_robot_exits_as_it_would_on_its_own(starter, tmp_path):
    helped = forked(starter, [*ROBOT, "--help"], tmp_path / "help.log")
    assert helped.wait(timeout=30) == 0
    assert "--role" in (tmp_path / "help.log").read_text()
    # Ten that end at once, each perhaps before its answer is read.
    refused = [forked(starter, [*ROBOT, "--role", "king"], tmp_path / "bad.log") for _ in range(10)]
    assert [robot.wait(timeout=30) for robot in refused] == [2] * 10
    alone = subprocess.run([*ROBOT, "--role", "king"], capture_output=True, text=True, timeout=30)
    assert alone.returncode == 2
    assert (tmp_path / "bad.log").read_text() == alone.stderr


@pytest.mark.timeout(60)
def test_a_robot_that_cannot_write_its_log_fails_in_one_line(starter, tmp_path):
    robot = forked(starter, [*ROBOT, "--help"], tmp_path / "missing" / "f1.log")
    assert robot.wait(timeout=30) == 1
    said = (tmp_path / "robot-starter.log").read_text().splitlines()
    assert [line for line in said if "cannot write its log" in line and "missing" in line]


@pytest.mark.timeout(60)
def test_a_forked_robot_is_signalled_and_waited_for_by_pid(starter, tmp_path):
    robot = forked(starter, WAITING, tmp_path / "f1.log")
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            robot.wait(timeout=0.2)
        assert robot.poll() is None
        assert command_of(robot.pid).split() == WAITING, "ps shows the robot's own command"
        # As lean as a robot started alone (tests/contract/test_boundaries.py): no OpenSSL,
        # no physics, no viewer.
        libraries = Path(f"/proc/{robot.pid}/maps").read_text()
        assert not [name for name in ("libcrypto", "chipmunk", "rerun") if name in libraries]
        robot.send_signal(signal.SIGKILL)
        assert robot.wait(timeout=30) == -signal.SIGKILL
    finally:
        kill_quietly(robot.pid, signal.SIGKILL)


@pytest.mark.timeout(60)
def test_a_dead_starter_s_robots_are_ended_and_later_ones_start_on_their_own(starter, tmp_path):
    robot = forked(starter, WAITING, tmp_path / "f1.log")
    try:
        assert starter.pid is not None
        kill_quietly(starter.pid, signal.SIGKILL)
        # Nobody would report its end: the launcher ends it and counts it killed.
        assert robot.wait(timeout=30) == -signal.SIGKILL
        alone = start_process(
            [*ROBOT, "--help"], tmp_path / "alone.log", append=False, starter=starter
        )
        assert isinstance(alone, subprocess.Popen)
        assert alone.wait(timeout=30) == 0
    finally:
        kill_quietly(robot.pid, signal.SIGKILL)


@pytest.mark.timeout(60)
def test_the_starter_refuses_bad_requests_in_one_line_and_serves_on(tmp_path):
    with (tmp_path / "starter.log").open("wb") as errors:
        starter = subprocess.Popen(
            [sys.executable, "-m", "agents.starter", "robot"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=errors,
        )
    assert starter.stdin is not None and starter.stdout is not None
    try:
        for line in (
            b"not json\n",
            b'["a list"]\n',
            json.dumps({"command": ["sh", "-c", "true"], "log": "x"}).encode() + b"\n",
            json.dumps({"command": ROBOT, "log": 3}).encode() + b"\n",
        ):
            starter.stdin.write(line)
            starter.stdin.flush()
            assert "refused" in json.loads(starter.stdout.readline())
        request = {"command": [*ROBOT, "--help"], "log": str(tmp_path / "help.log")}
        starter.stdin.write(json.dumps(request).encode() + b"\n")
        starter.stdin.flush()
        pid = json.loads(starter.stdout.readline())["started"]
        assert json.loads(starter.stdout.readline()) == {"exited": pid, "code": 0}
        starter.stdin.close()
        assert starter.wait(timeout=30) == 0
    finally:
        kill_quietly(starter.pid, signal.SIGKILL)
    refusals = [
        line for line in (tmp_path / "starter.log").read_text().splitlines() if "refused" in line
    ]
    assert len(refusals) == 4
