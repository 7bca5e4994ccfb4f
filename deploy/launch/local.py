"""`talkbots run`: the world and one process per robot, as children on this machine."""

from __future__ import annotations

import logging
import signal
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Literal

from bus.keys import new_instance
from bus.transport import free_port
from deploy.launch.children import (
    Child,
    child_command,
    end_children,
    restart,
    restart_logged,
    signal_children,
    wait_for_listener,
)
from deploy.launch.supervisor import POLL_SECS, Supervisor
from schemas.processes import (
    DashboardOptions,
    RobotOptions,
    RouterOptions,
    TroupeOptions,
    WorldOptions,
)
from schemas.runfiles import RunFolder
from schemas.settings import GameSettings
from schemas.transport import TransportSettings

log = logging.getLogger("talkbots.launch")

#: Children the supervisor restarts when they die: robots (they take up their checkpoints)
#: and the router (its clients reconnect by themselves).
RESTARTABLE_ROLES = ("leader", "follower", "router")


def new_run_id(seed: int) -> str:
    return f"{datetime.now(UTC):%Y%m%d-%H%M%S}-s{seed}-{new_instance()[:4]}"


@dataclass
class TroupeRun:
    run_id: str
    run_dir: Path
    supervisor: Supervisor

    @property
    def children(self) -> list[Child]:
        return self.supervisor.children

    @property
    def interrupted(self) -> bool:
        return self.supervisor.signum is not None

    @property
    def failure(self) -> str | None:
        return self.supervisor.failure

    def child(self, role: str) -> Child | None:
        return next((c for c in self.children if c.role == role), None)

    def spawn(self, name: str, role: str, robot_id: str | None, command: list[str]) -> Child:
        return self.supervisor.spawn(self.run_dir, name, role, robot_id, command)


def start_troupe(
    settings: GameSettings,
    options: TroupeOptions,
    supervisor: Supervisor,
    *,
    outside: Mapping[str, Sequence[str]] | None = None,
) -> TroupeRun:
    """Start a troupe's processes under `supervisor`. With --secure every process talks mutual
    TLS through a router child that enforces the folder's access control. `outside` runs, for
    a robot id, a command of someone else's in place of talkbots' robot, `{run}`, `{id}` and
    `{endpoint}` in its arguments replaced by the run, the id and where to connect."""
    run_id = options.run_id or new_run_id(settings.seed)
    folder = RunFolder(options.runs_dir / run_id)
    run_dir = supervisor.run_dir = folder.path
    settings_path = folder.write_settings(settings)
    port = free_port()
    secure = None if options.secure is None else options.secure.resolve()
    endpoint = f"{'tls' if secure else 'tcp'}/127.0.0.1:{port}"
    # Where another process (a late dashboard, a test's fuzzer) can join this troupe.
    folder.write_endpoint(endpoint)
    troupe = TroupeRun(run_id=run_id, run_dir=run_dir, supervisor=supervisor)
    supervisor.start_robot_starter(run_dir)
    level = options.log_level
    # peer: robots connect to the world and mesh by gossip. router: a router child in the
    # middle, every other process a client of it (one link each, however many robots).
    through_router = options.through_router(settings.robots)
    if through_router:
        router = RouterOptions(transport=TransportSettings(listen=(endpoint,), credentials=secure))
        troupe.spawn("router", "router", None, child_command(router, log_level=level))
        if not wait_for_listener(port):
            log.error("the router is not listening on %s after 30 s", endpoint)
        client = TransportSettings(mode="client", connect=(endpoint,), credentials=secure)
        world_transport = robot_transport = client
    else:
        world_transport = TransportSettings(listen=(endpoint,))
        robot_transport = TransportSettings(connect=(endpoint,))
    world = WorldOptions(
        run=run_id,
        settings_path=settings_path,
        runs_dir=options.runs_dir,
        transport=world_transport,
        action_timeout_secs=options.action_timeout_secs,
        start_timeout_secs=options.start_timeout_secs,
        pace_hz=options.pace_hz,
        observers=0 if options.dashboard_mode == "none" else 1,
    )
    troupe.spawn("world", "world", None, child_command(world, log_level=level))
    if not through_router and not wait_for_listener(port):
        log.error("the world is not listening on %s after 30 s", endpoint)
    for index, robot_id in enumerate(settings.robot_ids):
        role: Literal["leader", "follower"] = "leader" if index == 0 else "follower"
        if outside and robot_id in outside:
            fill = {"run": run_id, "id": robot_id, "endpoint": endpoint}
            fill["leader"] = settings.leader_id
            command = [part.format(**fill) for part in outside[robot_id]]
            troupe.spawn(robot_id, role, robot_id, command)
            continue
        robot = RobotOptions(
            robot_id=robot_id,
            role=role,
            leader_id=settings.leader_id,
            run=run_id,
            transport=robot_transport,
            start_timeout_secs=options.start_timeout_secs,
            checkpoint_dir=folder.checkpoints,
        )
        troupe.spawn(robot_id, robot.role, robot_id, child_command(robot, log_level=level))
    spawn_dashboard(troupe, options, settings_path, robot_transport, folder.recording)
    return troupe


def spawn_dashboard(
    troupe: TroupeRun,
    options: TroupeOptions,
    settings_path: Path,
    transport: TransportSettings,
    recording: Path,
    *,
    population: bool = False,
) -> None:
    """The run's dashboard child, in the sink --dashboard chose (none: no child)."""
    mode = options.dashboard_mode
    if mode == "none":
        return
    dashboard = DashboardOptions(
        run=troupe.run_id,
        population=population,
        settings_path=settings_path,
        transport=transport,
        save_path=recording if mode == "save" else None,
        spawn=mode == "spawn",
        web=mode == "web",
        url=options.dashboard_url if mode == "url" else None,
    )
    level = options.log_level
    troupe.spawn("dashboard", "dashboard", None, child_command(dashboard, log_level=level))


def dashboard_url(troupe: TroupeRun, *, timeout_secs: float = 30.0) -> str | None:
    """The web viewer URL the dashboard child printed, once it has."""
    import time

    child = troupe.child("dashboard")
    deadline = time.monotonic() + timeout_secs
    while child is not None and time.monotonic() < deadline and child.running():
        if troupe.interrupted:
            return None
        for line in child.log_path.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("dashboard: http"):
                return line.removeprefix("dashboard: ")
        troupe.supervisor.wait_on([child])
    return None


def supervise(
    troupe: TroupeRun,
    *,
    on_progress: Callable[[int], None] | None = None,
    keep_serving: bool = False,
    restart_policy: str = "never",
    max_restarts: int = 3,
) -> None:
    """Run until the world exits; an ending signal stops the whole troupe, world first. A robot
    that dies early is restarted (restart_policy "on-failure", up to max_restarts times each;
    it takes up its checkpoint) or stops the whole troupe ("never"). keep_serving: a web
    dashboard stays up after the run until a signal ends it."""
    from deploy.launch.progress import LineCounter

    supervisor = troupe.supervisor
    world = troupe.child("world")
    assert world is not None
    progress = LineCounter(RunFolder(troupe.run_dir).log)
    while world.running() or _restart_world(troupe, world, restart_policy, max_restarts):
        if supervisor.interrupted.is_set():
            signal_children([world], signal.SIGTERM)
            break
        for child in troupe.children:
            if child is not world:
                _mind(troupe, child, world, restart_policy, max_restarts)
        if on_progress is not None:
            on_progress(progress.count())
        supervisor.wait_on([world], POLL_SECS)
    serving = troupe.child("dashboard") if keep_serving else None
    if serving is not None and not supervisor.interrupted.is_set():
        serve_until_closed(troupe, serving)
    end_children(troupe.children)


def serve_until_closed(troupe: TroupeRun, dashboard: Child) -> None:
    """After the run, a web dashboard keeps serving its view until an ending signal."""
    supervisor = troupe.supervisor
    log.warning("the run is over; the dashboard keeps serving until Ctrl-C")
    while not supervisor.interrupted.is_set() and dashboard.running():
        supervisor.wait_on([dashboard], POLL_SECS)
    # A signal that only closes the viewer is not a failure of the run.
    supervisor.signum = None
    signal_children([dashboard], signal.SIGTERM)


def _mind(troupe: TroupeRun, child: Child, world: Child, policy: str, max_restarts: int) -> None:
    """Restart a child that died, or stop the troupe for it."""
    code = child.process.poll()
    if code in (None, 0):
        return  # a robot exits 0 only when the world told it to stop
    restartable = child.role in RESTARTABLE_ROLES and policy != "never"
    if restartable and len(child.restarts) < max_restarts:
        restart_logged(child, code, max_restarts)
    elif troupe.failure is None:
        troupe.supervisor.fail(f"{child.name} (pid {child.pid}) exited with {code}")
        signal_children([world], signal.SIGTERM)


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
