"""The processes a launcher starts: their argv (from each process's options model), starting
and restarting them with a log file each, and ending them by PID."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from pydantic import BaseModel

from deploy.launch.starter import RobotStarter, robot_command
from schemas.flags import to_argv
from schemas.population_processes import ArenaOptions, PopulationRobotOptions
from schemas.processes import DashboardOptions, RobotOptions, RouterOptions, WorldOptions
from schemas.runfiles import RunFolder

log = logging.getLogger("talkbots.launch")

#: How long children get to end by themselves, then after SIGTERM, before SIGKILL.
GRACE_SECS = 10.0
#: Each process's own entry: a robot or a world imports nothing of the command line.
ENTRIES: dict[type[BaseModel], tuple[str, str]] = {
    RobotOptions: ("agents", "robot"),
    WorldOptions: ("world", "world"),
    DashboardOptions: ("deploy.cli", "dashboard"),
    RouterOptions: ("deploy.cli", "router"),
    ArenaOptions: ("world", "arena"),
    PopulationRobotOptions: ("agents", "population-robot"),
}


def child_command(options: BaseModel, *, log_level: str) -> list[str]:
    """The argv that starts the process these options describe, with exactly these options."""
    module, command = ENTRIES[type(options)]
    return [sys.executable, "-m", module, "--log-level", log_level, command, *to_argv(options)]


def wait_for_listener(port: int, *, timeout_secs: float = 30.0) -> bool:
    """Whether something accepts TCP connections on 127.0.0.1:port within the timeout.

    Peers that connect before the world listens retry on a backoff of up to 4 s, and in our
    measurements some never joined the troupe's gossip; starting them after is cheaper.
    """
    deadline = time.monotonic() + timeout_secs
    while time.monotonic() < deadline:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.settimeout(0.5)
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.05)  # a retry pause between connection attempts, not a wait for a result
    return False


class ChildProcess(Protocol):
    """What a launcher asks of a child: a subprocess.Popen, or a robot the starter forked."""

    @property
    def pid(self) -> int: ...
    @property
    def returncode(self) -> int | None: ...
    def poll(self) -> int | None: ...
    def wait(self, timeout: float | None = None) -> int: ...
    def send_signal(self, signum: int) -> None: ...


@dataclass
class Child:
    name: str
    role: str
    robot_id: str | None
    process: ChildProcess
    log_path: Path
    command: list[str] = field(default_factory=list)
    #: Earlier processes of this child, restarted by the supervisor: (pid, exit code).
    restarts: list[tuple[int, int]] = field(default_factory=list)
    #: Forks this child (a robot) when it starts again; None: started on its own.
    starter: RobotStarter | None = None

    @property
    def pid(self) -> int:
        return self.process.pid

    def running(self) -> bool:
        return self.process.poll() is None


def start_process(
    command: list[str], log_path: Path, *, append: bool, starter: RobotStarter | None = None
) -> ChildProcess:
    """Start a command with its output in log_path: a robot forked by the starter if there
    is one, anything else (or a robot the starter cannot fork) as a process of its own."""
    if starter is not None and robot_command(command) is not None:
        forked = starter.fork(command, log_path, append=append)
        if forked is not None:
            return forked
    with log_path.open("ab" if append else "wb") as output:
        # Own session: a Ctrl-C at the terminal reaches the launcher only, which then stops
        # its processes in order (the world first, so it can tell the robots).
        return subprocess.Popen(
            command,
            stdout=output,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )


def start_child(
    folder: Path,
    name: str,
    role: str,
    robot_id: str | None,
    command: list[str],
    *,
    starter: RobotStarter | None = None,
) -> Child:
    log_path = RunFolder(folder).process_log(name)
    process = start_process(command, log_path, append=False, starter=starter)
    return Child(name, role, robot_id, process, log_path, command, starter=starter)


def restart(child: Child) -> None:
    """Start a child's command again (its log goes on in the same file)."""
    child.restarts.append((child.pid, child.process.returncode or 0))
    child.process = start_process(child.command, child.log_path, append=True, starter=child.starter)


def restart_logged(child: Child, code: int, max_restarts: int, *, resume: bool = False) -> None:
    """Restart a child that died, saying so (resume: a world or arena taking the run up from
    its log)."""
    log.warning(
        "%s (pid %d) exited with %s; restarting it (%d of %d)",
        child.name,
        child.pid,
        code,
        len(child.restarts) + 1,
        max_restarts,
    )
    if resume and "--resume" not in child.command:
        child.command = [*child.command, "--resume"]
    restart(child)


def signal_children(children: list[Child], signum: int) -> None:
    for child in children:
        if child.running():
            with contextlib.suppress(ProcessLookupError):
                os.kill(child.pid, signum)


def end_children(children: list[Child], *, grace_secs: float = GRACE_SECS) -> None:
    """Wait for the children to end by themselves, then SIGTERM, then SIGKILL, by PID."""
    for signum in (None, signal.SIGTERM, signal.SIGKILL):
        if signum is not None:
            signal_children(children, signum)
        deadline = time.monotonic() + grace_secs
        while (alive := [c for c in children if c.running()]) and time.monotonic() < deadline:
            with contextlib.suppress(subprocess.TimeoutExpired):
                alive[0].process.wait(timeout=max(0.01, deadline - time.monotonic()))
        if not any(c.running() for c in children):
            return
