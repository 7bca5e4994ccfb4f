"""`talkbots run`: the world and one process per robot, as children on this machine."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from agents.node import LEADER_ID
from schemas.settings import GameSettings, robot_ids
from world.engine import IterationRecord

log = logging.getLogger("talkbots.launch")

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130
#: How long robots get to stop by themselves after the world is done, then SIGTERM, then SIGKILL.
GRACE_SECS = 10.0
POLL_SECS = 0.1
#: Children the supervisor restarts when they die: robots (they take up their checkpoints)
#: and the router (its clients reconnect by themselves).
RESTARTABLE_ROLES = ("leader", "follower", "router")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that the OS says is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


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


def new_run_id(seed: int) -> str:
    return f"{datetime.now(UTC):%Y%m%d-%H%M%S}-s{seed}-{uuid.uuid4().hex[:4]}"


@dataclass
class Child:
    name: str
    role: str
    robot_id: str | None
    process: subprocess.Popen[bytes]
    log_path: Path
    command: list[str] = field(default_factory=list)
    #: Earlier processes of this child, restarted by the supervisor: (pid, exit code).
    restarts: list[tuple[int, int]] = field(default_factory=list)

    @property
    def pid(self) -> int:
        return self.process.pid


@dataclass
class TroupeRun:
    run_id: str
    run_dir: Path
    children: list[Child] = field(default_factory=list)
    interrupted: bool = False
    failure: str | None = None
    #: Epoch seconds when the first child was started.
    started_at: float = field(default_factory=time.time)

    def alive(self) -> list[Child]:
        return [c for c in self.children if c.process.poll() is None]


@contextlib.contextmanager
def ctrl_c_caught() -> Iterator[threading.Event]:
    """While inside: a Ctrl-C (SIGINT) sets the event instead of raising, so the supervisor
    can stop its processes in order; the previous handler comes back afterwards."""
    caught = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.set())
    try:
        yield caught
    finally:
        signal.signal(signal.SIGINT, previous)


def cli_command(*arguments: str, log_level: str) -> list[str]:
    # Robots start through their lean entry point (agents/__main__.py: less memory each).
    module = "agents" if arguments[:1] == ("robot",) else "deploy.cli"
    return [sys.executable, "-m", module, "--log-level", log_level, *arguments]


def _start_process(command: list[str], log_path: Path, *, append: bool) -> subprocess.Popen[bytes]:
    with log_path.open("ab" if append else "wb") as output:
        # Own session: a Ctrl-C at the terminal reaches the launcher only, which then stops
        # the troupe in order (world first, so it can tell the robots).
        return subprocess.Popen(
            command,
            stdout=output,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )


def spawn(
    troupe: TroupeRun, name: str, role: str, robot_id: str | None, command: list[str]
) -> Child:
    log_path = troupe.run_dir / f"{name}.log"
    process = _start_process(command, log_path, append=False)
    child = Child(name, role, robot_id, process, log_path, command)
    troupe.children.append(child)
    return child


def restart(child: Child) -> None:
    """Start a child's command again (its log goes on in the same file)."""
    child.restarts.append((child.pid, child.process.returncode or 0))
    child.process = _start_process(child.command, child.log_path, append=True)


def start_troupe(
    settings: GameSettings,
    *,
    runs_dir: Path,
    run_id: str | None = None,
    pace_hz: float | None = None,
    action_timeout_secs: float = 10.0,
    start_timeout_secs: float = 60.0,
    log_level: str = "INFO",
    dashboard: str = "none",
    dashboard_url: str | None = None,
    topology: str = "peer",
    secure: Path | None = None,
) -> TroupeRun:
    """Start a troupe's processes. secure: a `talkbots secure init` folder; every process then
    talks mutual TLS through a router child that enforces the folder's access control."""
    run_id = run_id or new_run_id(settings.seed)
    run_dir = runs_dir / run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    settings_path = run_dir / "settings.json"
    settings_path.write_text(settings.model_dump_json(indent=1) + "\n", encoding="utf-8")
    port = free_port()
    if secure is not None:
        topology = "router"
    endpoint = f"{'tls' if secure else 'tcp'}/127.0.0.1:{port}"
    credentials = [] if secure is None else ["--secure", str(secure.resolve())]
    # Where another process (a late dashboard, a test's fuzzer) can join this troupe.
    (run_dir / "endpoint").write_text(endpoint + "\n", encoding="utf-8")
    troupe = TroupeRun(run_id=run_id, run_dir=run_dir)
    # peer: robots connect to the world and mesh by gossip. router: a router child in the
    # middle, every other process a client of it (one link each, however many robots).
    if topology == "router":
        spawn(
            troupe,
            "router",
            "router",
            None,
            cli_command("router", "--listen", endpoint, *credentials, log_level=log_level),
        )
        if not wait_for_listener(port):
            log.error("the router is not listening on %s after 30 s", endpoint)
        world_transport = ["--mode", "client", "--connect", endpoint, *credentials]
        robot_transport = ["--mode", "client", "--connect", endpoint, *credentials]
    else:
        world_transport = ["--listen", endpoint]
        robot_transport = ["--connect", endpoint]
    world = [
        "world",
        "--run",
        run_id,
        "--settings",
        str(settings_path),
        "--runs-dir",
        str(runs_dir),
        *world_transport,
        "--action-timeout",
        str(action_timeout_secs),
        "--start-timeout",
        str(start_timeout_secs),
    ]
    if pace_hz:
        world += ["--pace", str(pace_hz)]
    if dashboard != "none":
        world += ["--observers", "1"]
    spawn(troupe, "world", "world", None, cli_command(*world, log_level=log_level))
    if topology == "peer" and not wait_for_listener(port):
        log.error("the world is not listening on %s after 30 s", endpoint)
    for robot_id in robot_ids(settings.robots):
        role = "leader" if robot_id == LEADER_ID else "follower"
        robot = [
            "robot",
            "--id",
            robot_id,
            "--role",
            role,
            "--run",
            run_id,
            *robot_transport,
            "--start-timeout",
            str(start_timeout_secs),
            "--checkpoint-dir",
            str(run_dir / "checkpoints"),
        ]
        spawn(troupe, robot_id, role, robot_id, cli_command(*robot, log_level=log_level))
    if dashboard != "none":
        viewer = {
            "save": ["--save", str(run_dir / "run.rrd")],
            "spawn": ["--spawn"],
            "web": ["--web"],
            "url": ["--url", str(dashboard_url)],
        }[dashboard]
        watch = [
            "dashboard",
            "--run",
            run_id,
            "--settings",
            str(settings_path),
            *robot_transport,
            *viewer,
        ]
        spawn(troupe, "dashboard", "dashboard", None, cli_command(*watch, log_level=log_level))
    return troupe


def signal_children(children: list[Child], signum: int) -> None:
    for child in children:
        if child.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(child.pid, signum)


def end_troupe(troupe: TroupeRun) -> None:
    """Wait for the children to end by themselves, then SIGTERM, then SIGKILL, by PID."""
    for signum in (None, signal.SIGTERM, signal.SIGKILL):
        if signum is not None:
            signal_children(troupe.alive(), signum)
        deadline = time.monotonic() + GRACE_SECS
        while troupe.alive() and time.monotonic() < deadline:
            with contextlib.suppress(subprocess.TimeoutExpired):
                troupe.alive()[0].process.wait(timeout=max(0.01, deadline - time.monotonic()))
        if not troupe.alive():
            return


def dashboard_url(troupe: TroupeRun, *, timeout_secs: float = 30.0) -> str | None:
    """The web viewer URL the dashboard child printed, once it has."""
    child = next((c for c in troupe.children if c.role == "dashboard"), None)
    deadline = time.monotonic() + timeout_secs
    while child is not None and time.monotonic() < deadline and child.process.poll() is None:
        for line in child.log_path.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("dashboard: http"):
                return line.removeprefix("dashboard: ")
        with contextlib.suppress(subprocess.TimeoutExpired):
            child.process.wait(timeout=POLL_SECS)
    return None


def supervise(
    troupe: TroupeRun,
    *,
    on_progress: Callable[[int], None] | None = None,
    keep_serving: bool = False,
    restart_policy: str = "never",
    max_restarts: int = 3,
) -> None:
    """Run until the world exits; Ctrl-C stops the whole troupe. A robot that dies early is
    restarted (restart_policy "on-failure", up to max_restarts times each; it takes up its
    checkpoint) or stops the whole troupe ("never"). keep_serving: a web dashboard stays up
    after the run until Ctrl-C."""
    world = next(c for c in troupe.children if c.role == "world")
    log_path = troupe.run_dir / "log.jsonl"

    def interrupt(signum: int, frame: Any) -> None:
        troupe.interrupted = True

    progress = LineCounter(log_path)
    previous = signal.signal(signal.SIGINT, interrupt)
    try:
        while world.process.poll() is None or _restart_world(
            troupe, world, restart_policy, max_restarts
        ):
            if troupe.interrupted:
                signal_children([world], signal.SIGTERM)
                break
            for child in troupe.children:
                if child is world:
                    continue
                code = child.process.poll()
                # A robot exits 0 only when the world told it to stop; anything else is a death.
                restartable = child.role in RESTARTABLE_ROLES and restart_policy != "never"
                if code not in (None, 0) and restartable and len(child.restarts) < max_restarts:
                    log.warning(
                        "%s (pid %d) exited with %s; restarting it (%d of %d)",
                        child.name,
                        child.pid,
                        code,
                        len(child.restarts) + 1,
                        max_restarts,
                    )
                    restart(child)
                    continue
                if code not in (None, 0) and troupe.failure is None:
                    troupe.failure = f"{child.name} (pid {child.pid}) exited with {code}"
                    log.error("%s; stopping the troupe", troupe.failure)
                    signal_children([world], signal.SIGTERM)
            if on_progress is not None:
                on_progress(progress.count())
            with contextlib.suppress(subprocess.TimeoutExpired):
                world.process.wait(timeout=POLL_SECS)
        serving = [c for c in troupe.children if c.role == "dashboard" and keep_serving]
        if serving and not troupe.interrupted:
            log.warning("the run is over; the dashboard keeps serving until Ctrl-C")
            while not troupe.interrupted and serving[0].process.poll() is None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    serving[0].process.wait(timeout=POLL_SECS)
            troupe.interrupted = False  # a Ctrl-C that only closes the viewer is not a failure
            signal_children(serving, signal.SIGTERM)
        end_troupe(troupe)
    finally:
        signal.signal(signal.SIGINT, previous)
        end_troupe(troupe)


class LineCounter:
    """Lines in a growing file, reading only what was added since the last count (counting
    the whole log every poll made the launcher's cost grow with the run)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        self.lines = 0

    def count(self) -> int:
        try:
            with self.path.open("rb") as file:
                if file.seek(0, os.SEEK_END) < self.offset:
                    self.offset = self.lines = 0  # cut shorter (a resumed world's torn line)
                file.seek(self.offset)
                added = file.read()
        except FileNotFoundError:
            return self.lines
        complete = added.rfind(b"\n") + 1
        self.lines += added.count(b"\n", 0, complete)
        self.offset += complete
        return self.lines


def _restart_world(troupe: TroupeRun, world: Child, policy: str, max_restarts: int) -> bool:
    """A world killed by a signal it was not sent by us is restarted to take the run up from
    its log (the robots wait for it); True if it was."""
    code = world.process.returncode
    if policy == "never" or troupe.interrupted or code is None or code >= 0:
        return False
    if len(world.restarts) >= max_restarts:
        return False
    log.warning("the world (pid %d) died of signal %d; restarting it to resume", world.pid, -code)
    if "--resume" not in world.command:
        world.command = [*world.command, "--resume"]
    restart(world)
    return True


def read_records(run_dir: Path) -> list[IterationRecord]:
    records: list[IterationRecord] = []
    path = run_dir / "log.jsonl"
    if not path.exists():
        return records
    with path.open(encoding="utf-8") as lines:
        for line in lines:
            entry = json.loads(line)
            records.append(IterationRecord.from_json(entry))
    return records


def finish_summary(troupe: TroupeRun) -> dict[str, Any]:
    path = troupe.run_dir / "summary.json"
    summary: dict[str, Any] = (
        json.loads(path.read_text(encoding="utf-8")) if path.exists() else {"outcome": "no summary"}
    )
    summary["processes"] = [
        {
            "name": c.name,
            "pid": c.pid,
            "role": c.role,
            "robot_id": c.robot_id,
            "exit_code": c.process.returncode,
            "log": str(c.log_path),
            "restarts": [{"pid": pid, "exit_code": code} for pid, code in c.restarts],
        }
        for c in troupe.children
    ]
    ready_at = summary.get("troupe_ready_at")
    summary["startup_seconds"] = None if ready_at is None else ready_at - troupe.started_at
    summary["failure"] = troupe.failure
    summary["interrupted"] = troupe.interrupted
    path.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return summary


def exit_code(troupe: TroupeRun) -> int:
    if troupe.interrupted:
        return EXIT_INTERRUPTED
    if troupe.failure is not None:
        return EXIT_FAILED
    codes = [c.process.returncode for c in troupe.children]
    return EXIT_OK if all(code == 0 for code in codes) else EXIT_FAILED


def write_run_json(
    path: Path, summary: dict[str, Any], records: list[IterationRecord], out: IO[str] | None = None
) -> None:
    document = {
        "settings": summary.get("settings"),
        "records": [r.as_json() for r in records],
        "convergence_iteration": summary.get("convergence_iteration"),
        "relearning_iterations": summary.get("relearning_iterations"),
        "lexicon": summary.get("lexicon"),
        "tables": summary.get("tables"),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
