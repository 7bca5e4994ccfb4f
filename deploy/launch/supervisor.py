"""One supervisor for every launcher (`run`, `launch`, `launch --ssh`, `soak`): from before
the first child starts until the last has ended, SIGINT, SIGTERM and SIGHUP end the launch in
order instead of leaving its processes behind; and the run folder says how it ended."""

from __future__ import annotations

import contextlib
import logging
import signal
import subprocess
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any, Literal

from bus.lifecycle import ENDING_SIGNALS, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK
from deploy.launch.children import Child, end_children, start_child
from deploy.launch.starter import RobotStarter, robot_command
from schemas.runfiles import LauncherEnd, RunFolder

log = logging.getLogger("talkbots.launch")
POLL_SECS = 0.1


class Supervisor:
    """Catches the ending signals while inside (`with Supervisor(...)`), holds the children,
    and on leaving ends every child still running, by PID, and writes `ended-<who>.json`."""

    def __init__(self, run_dir: Path, *, who: str) -> None:
        self.run_dir = run_dir
        self.who = who
        self.children: list[Child] = []
        #: The ending signal caught, if one was.
        self.signum: int | None = None
        self.failure: str | None = None
        self.interrupted = threading.Event()
        self._previous: dict[int, Any] = {}
        #: Epoch seconds when the supervisor began, before any child started.
        self.started_at = time.time()
        #: The process this launcher's robots are forked from, once one is.
        self.starter: RobotStarter | None = None

    def _caught(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum
            log.warning("%s: caught %s; ending the run", self.who, signal.Signals(signum).name)
        self.interrupted.set()

    def __enter__(self) -> Supervisor:
        for signum in ENDING_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._caught)
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            end_children(self.children)
            if self.starter is not None:
                self.starter.close()
        finally:
            for signum, handler in self._previous.items():
                signal.signal(signum, handler)
            self.record()

    def start_robot_starter(self, log_dir: Path, command: str = "robot") -> None:
        """Start the process robots are forked from now, so that its imports overlap the
        world's start; the first robot waits for them."""
        if self.starter is None:
            log_path = RunFolder(log_dir).process_log("robot-starter")
            self.starter = RobotStarter(log_path, (command,))
        self.starter.start()

    def spawn(
        self, folder: Path, name: str, role: str, robot_id: str | None, command: list[str]
    ) -> Child:
        """Start a child, with its log in `folder`: a robot forked by the robot starter."""
        starter, robot = None, robot_command(command)
        if robot is not None:
            self.start_robot_starter(folder, robot)
            starter = self.starter
        child = start_child(folder, name, role, robot_id, command, starter=starter)
        self.children.append(child)
        return child

    def alive(self) -> list[Child]:
        return [c for c in self.children if c.running()]

    def fail(self, reason: str) -> None:
        if self.failure is None:
            self.failure = reason
            log.error("%s; stopping", reason)

    def wait_on(self, children: list[Child], timeout_secs: float = POLL_SECS) -> None:
        """Wait until the first running one of `children` ends, or the timeout."""
        running = [c for c in children if c.running()]
        if running:
            with contextlib.suppress(subprocess.TimeoutExpired):
                running[0].process.wait(timeout=timeout_secs)
        else:
            self.interrupted.wait(timeout_secs)

    def exit_code(self) -> int:
        if self.signum is not None:
            return EXIT_INTERRUPTED
        if self.failure is not None:
            return EXIT_FAILED
        codes = [c.process.returncode for c in self.children]
        return EXIT_OK if all(code == 0 for code in codes) else EXIT_FAILED

    def how(self) -> Literal["completed", "failed", "signal"]:
        if self.signum is not None:
            return "signal"
        return "failed" if self.exit_code() else "completed"

    def record(self) -> None:
        """The run folder's record of how this launcher's share of the run ended."""
        end = LauncherEnd(
            launcher=self.who,
            how=self.how(),
            signal=None if self.signum is None else signal.Signals(self.signum).name,
            failure=self.failure,
            exit_code=self.exit_code(),
            started_at=self.started_at,
            ended_at=time.time(),
            processes={c.name: c.process.returncode for c in self.children},
        )
        RunFolder(self.run_dir).write_end(end)
