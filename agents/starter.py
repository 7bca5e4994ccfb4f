"""`python -m agents.starter COMMAND...`: the robot starter. It imports the robot commands'
code once, then forks every robot its launcher asks for. Each robot is still its own OS process
with its own zenoh session, from the same code a robot started with `python -m agents` runs;
it only skips the interpreter's start and the imports: about 0.4 s of CPU a robot, so 64 robots
on 2 cores took over 10 s to start (docs/benchmarks.md).

The launcher's side is deploy/launch/starter.py. They speak JSON, one object a line: the
launcher writes `{"command": argv, "log": path, "append": bool}` to the starter's stdin, argv
being the `python -m agents ...` command the robot would have run; the starter answers on its
stdout `{"started": pid}`, or `{"refused": why}`, and, when a robot has ended,
`{"exited": pid, "code": code}` with the code as subprocess gives it (-N for signal N). It ends
when its stdin closes. A robot's cmdline, as ps shows it, is the command it would have run.
"""

from __future__ import annotations

import json
import logging
import os
import selectors
import sys
from pathlib import Path
from typing import Any

import setproctitle

from agents.entry import ROBOT_COMMANDS, prepare_interpreter, robot_group

log = logging.getLogger("talkbots.starter")
#: The argv prefix of a robot's own command, after the interpreter: the part the starter skips.
ROBOT_ENTRY = ["-m", "agents"]


def preload(commands: list[str]) -> None:
    """Import the code of these robot commands, so that the robots forked have it."""
    group = robot_group()
    for command in commands:
        if command not in ROBOT_COMMANDS:
            raise SystemExit(f"the robot starter: no robot command {command!r}")
        group.load(command)


def refusal(request: Any) -> str | None:
    """Why this request cannot be forked, or None."""
    if not isinstance(request, dict):
        return "not a JSON object"
    command, log_path = request.get("command"), request.get("log")
    if not isinstance(command, list) or not all(isinstance(part, str) for part in command):
        return "command is not a list of strings"
    if command[1:3] != ROBOT_ENTRY:
        return f"not a robot's command: {' '.join(command[:3])}"
    if not isinstance(log_path, str):
        return "log is not a path"
    return None


class Starter:
    """The serving loop: fork requests in, robots' ends out (each watched by a pidfd)."""

    def __init__(self, requests: int, replies: int) -> None:
        self.requests, self.replies = requests, replies
        self.pending = b""
        #: The robots running: pid -> pidfd.
        self.running: dict[int, int] = {}

    def reply(self, **fields: Any) -> None:
        os.write(self.replies, json.dumps(fields).encode() + b"\n")

    def serve(self) -> dict[str, Any] | None:
        """Serve until stdin closes (None); in a forked robot, return its request."""
        with selectors.DefaultSelector() as selector:
            selector.register(self.requests, selectors.EVENT_READ)
            while True:
                for key, _ in selector.select():
                    if key.fd == self.requests:
                        chunk = os.read(self.requests, 65536)
                        if not chunk:
                            return None
                        forked = self.take(chunk, selector)
                        if forked is not None:
                            return forked
                    else:
                        self.reap(key.data, selector)

    def take(self, chunk: bytes, selector: selectors.BaseSelector) -> dict[str, Any] | None:
        *lines, self.pending = (self.pending + chunk).split(b"\n")
        for line in lines:
            why: str | None
            try:
                request = json.loads(line)
            except ValueError as error:
                request, why = None, f"not JSON: {error}"
            else:
                why = refusal(request)
            if why is not None:
                log.error("refused a request: %s", why)
                self.reply(refused=why)
                continue
            if self.fork(request, selector):
                return dict(request)
        return None

    def fork(self, request: dict[str, Any], selector: selectors.BaseSelector) -> bool:
        """Fork a robot; True in the robot."""
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            for pidfd in self.running.values():
                os.close(pidfd)
            os.close(self.requests)
            os.close(self.replies)
            return True
        pidfd = os.pidfd_open(pid)
        self.running[pid] = pidfd
        selector.register(pidfd, selectors.EVENT_READ, data=pid)
        self.reply(started=pid)
        return False

    def reap(self, pid: int, selector: selectors.BaseSelector) -> None:
        pidfd = self.running.pop(pid)
        selector.unregister(pidfd)
        os.close(pidfd)
        _, status = os.waitpid(pid, 0)
        self.reply(exited=pid, code=os.waitstatus_to_exitcode(status))


def become_robot(request: dict[str, Any]) -> None:
    """In the forked child: the robot's own session, log file and title, then its command."""
    os.setsid()
    flags = os.O_WRONLY | os.O_CREAT | (os.O_APPEND if request.get("append") else os.O_TRUNC)
    try:
        output = os.open(request["log"], flags, 0o644)
    except OSError as error:
        log.error("robot pid %d cannot write its log: %s", os.getpid(), error)
        raise SystemExit(1) from None
    os.dup2(output, 1)
    os.dup2(output, 2)
    os.close(output)
    for handler in logging.root.handlers[:]:
        logging.root.removeHandler(handler)
    command: list[str] = request["command"]
    # ps shows the command the robot stands for; top and pgrep the name every Python has.
    name = Path("/proc/self/comm").read_text().strip()
    setproctitle.setproctitle(" ".join(command))
    setproctitle.setthreadtitle(name)
    sys.argv = [command[0], *command[3:]]
    robot_group()(args=command[3:], prog_name="talkbots")


def main() -> None:
    prepare_interpreter()
    logging.basicConfig(
        level="INFO", format="%(asctime)s %(levelname)s %(name)s %(message)s", stream=sys.stderr
    )
    # The protocol keeps stdin and stdout to itself: anything else printed, by an import or
    # by a robot before it has its own log, goes to the starter's log.
    requests, replies = os.dup(0), os.dup(1)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    os.dup2(2, 1)
    commands = sys.argv[1:]
    preload(commands)
    log.info("ready to fork robots (%s), pid %d", ", ".join(commands), os.getpid())
    forked = Starter(requests, replies).serve()
    if forked is not None:
        become_robot(forked)


if __name__ == "__main__":
    main()
