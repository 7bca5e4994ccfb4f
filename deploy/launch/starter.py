"""The launcher's side of the robot starter (agents/starter.py): one starter process per
launcher, which forks the launcher's robots from a process that imported their code once.
A forked robot is handed back as a ForkedProcess, which answers what a launcher asks of a
subprocess.Popen (pid, poll, wait, returncode, signals by PID)."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import IO, Any

log = logging.getLogger("talkbots.launch")

#: How long a fork request waits for its answer: the first waits for the starter's imports.
FORK_TIMEOUT_SECS = 30.0
#: How long a closed starter gets to exit by itself before it is killed.
CLOSE_TIMEOUT_SECS = 5.0


class ForkedProcess:
    """A robot the starter forked: its exit code comes from the starter."""

    def __init__(self, pid: int, args: list[str]) -> None:
        self.pid = pid
        self.args = args
        self.returncode: int | None = None
        self._ended = threading.Event()

    def ended_with(self, code: int) -> None:
        self.returncode = code
        self._ended.set()

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if not self._ended.wait(timeout):
            raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        assert self.returncode is not None
        return self.returncode

    def send_signal(self, signum: int) -> None:
        if self.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signum)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def robot_command(command: list[str]) -> str | None:
    """The robot command ("robot", "population-robot") this argv runs if the starter can fork
    it: talkbots' own robot entry, run by this interpreter, as children.child_command writes
    it (a plan's `outside` robot or another Python is started as it says)."""
    own = command[:3] == [sys.executable, "-m", "agents"] and command[3:4] == ["--log-level"]
    return command[5] if own and len(command) > 5 else None


class RobotStarter:
    """Starts the starter process (start), forks robots from it (fork), ends it (close)."""

    def __init__(self, log_path: Path, commands: tuple[str, ...] = ("robot",)) -> None:
        self.log_path = log_path
        self.commands = commands
        self._process: subprocess.Popen[bytes] | None = None
        self._answers: queue.Queue[dict[str, Any] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._broken = False

    @property
    def pid(self) -> int | None:
        return None if self._process is None else self._process.pid

    def start(self) -> None:
        """Start the starter, which begins importing: call it early, the first fork waits."""
        if self._process is not None:
            return
        with self.log_path.open("ab") as output:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "agents.starter", *self.commands],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=output,
                start_new_session=True,  # a Ctrl-C reaches the launcher, which ends it
            )
        assert self._process.stdout is not None
        # Each starter its own answers and robots: a later one's are not an ended one's.
        self._answers = queue.Queue()
        reader = threading.Thread(
            target=self._read,
            args=(self._process.stdout, self._answers, {}),
            name="robot-starter",
            daemon=True,
        )
        reader.start()
        log.info("robot starter started (pid %d)", self._process.pid)

    def fork(self, command: list[str], log_path: Path, *, append: bool) -> ForkedProcess | None:
        """Fork this robot command; None if the starter cannot (the caller starts it itself)."""
        self.start()
        process = self._process
        assert process is not None and process.stdin is not None
        request = {"command": command, "log": str(log_path), "append": append}
        with self._lock:
            if self._broken:
                return None
            try:
                process.stdin.write(json.dumps(request).encode() + b"\n")
                process.stdin.flush()
                answer = self._answers.get(timeout=FORK_TIMEOUT_SECS)
            except (OSError, queue.Empty) as error:
                answer = {"refused": f"no answer ({error or 'timed out'})"}
            if answer is None or "started" not in answer:
                self._broken = True
                why = "it ended" if answer is None else answer["refused"]
                log.error(
                    "the robot starter cannot fork (%s; %s): robots start alone", why, self.log_path
                )
                return None
            forked: ForkedProcess = answer["started"]
        forked.args = command
        return forked

    def _read(
        self,
        lines: IO[bytes],
        answers: queue.Queue[dict[str, Any] | None],
        forked: dict[int, ForkedProcess],
    ) -> None:
        for line in lines:  # only the starter's answers are written there
            answer = json.loads(line)
            if "started" in answer:
                # Handed over whole: a robot that ends at once may be reported ended before
                # the one who asked for it has read this answer.
                pid = int(answer["started"])
                forked[pid] = ForkedProcess(pid, [])
                answers.put({"started": forked[pid]})
            elif "exited" in answer:
                ended = forked.pop(int(answer["exited"]), None)
                if ended is not None:
                    ended.ended_with(int(answer["code"]))
            else:
                answers.put(answer)
        answers.put(None)
        self._lost(forked)

    def _lost(self, forked: dict[int, ForkedProcess]) -> None:
        """The starter ended: robots it still runs have nobody to report their end, so they
        are ended (by PID) and count as killed."""
        for pid, robot in list(forked.items()):
            if robot.returncode is None:
                log.error("the robot starter ended before robot pid %d; killing it", pid)
                robot.kill()
                robot.ended_with(-signal.SIGKILL)
        forked.clear()

    def close(self) -> None:
        """End the starter: its stdin closes, it exits; killed by PID if it does not."""
        process, self._process = self._process, None
        if process is None:
            return
        assert process.stdin is not None
        with contextlib.suppress(OSError):
            process.stdin.close()
        try:
            process.wait(timeout=CLOSE_TIMEOUT_SECS)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
