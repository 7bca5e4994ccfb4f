"""`talkbots launch PLAN --host NAME`: start one host's share of a troupe described by a plan."""

from __future__ import annotations

import logging
import signal
import threading
import time
from pathlib import Path

from pydantic import BaseModel

from bus import keys
from deploy.launch.children import (
    Child,
    child_command,
    end_children,
    signal_children,
    wait_for_listener,
)
from deploy.launch.supervisor import Supervisor
from schemas.plan import HostPlan, LaunchPlan
from schemas.processes import RobotOptions, Role, RouterOptions, WorldOptions
from schemas.runfiles import RunFolder
from schemas.transport import TransportSettings

log = logging.getLogger("talkbots.launch")
POLL_SECS = 0.1
WATCH_CONNECT_MS = 2_000


def local(endpoint: str) -> str:
    """An endpoint this host listens on, as its own processes reach it."""
    return endpoint.replace("0.0.0.0", "127.0.0.1").replace("[::]", "127.0.0.1")


def check_secure_plan(plan: LaunchPlan) -> None:
    """A secure troupe meets at a router over TLS; say which host breaks that, in one line."""
    if not any(h.router for h in plan.hosts):
        raise ValueError("--secure: the plan has no router (set router = true on one host)")
    for host in plan.hosts:
        for endpoint in (*host.listen, *host.connect):
            if not endpoint.startswith("tls/"):
                raise ValueError(
                    f"--secure: host {host.name!r} has endpoint {endpoint}, not tls/HOST:PORT"
                )


def host_transport(
    plan: LaunchPlan, host: HostPlan, secure: Path | None = None, *, world: bool = False
) -> TransportSettings:
    """How a process of one host (other than its router) reaches the troupe: a peer world
    listens where the plan says; the robots beside it connect to it there."""
    if host.router:
        local_router = tuple(local(e) for e in host.listen)
        return TransportSettings(mode="client", connect=local_router, credentials=secure)
    if any(h.router for h in plan.hosts):
        return TransportSettings(mode="client", connect=host.connect, credentials=secure)
    if host.world and world:
        return TransportSettings(listen=host.listen)
    if host.world:
        return TransportSettings(connect=tuple(local(e) for e in host.listen))
    return TransportSettings(connect=host.connect)


def watch_transport(
    plan: LaunchPlan, host: HostPlan, secure: Path | None = None
) -> TransportSettings:
    """How this host's launcher watches the troupe's presence."""
    return host_transport(plan, host, secure).model_copy(update={"identity": "launcher"})


def start_host(
    plan: LaunchPlan,
    host: HostPlan,
    supervisor: Supervisor,
    *,
    runs_dir: Path,
    log_level: str,
    secure: Path | None = None,
) -> list[Child]:
    """Start this host's share of the plan under `supervisor`."""
    run_dir = runs_dir / plan.run
    settings_path = RunFolder(run_dir).write_settings(plan.game)

    def spawn(name: str, role: str, robot_id: str | None, options: BaseModel) -> None:
        command = child_command(options, log_level=log_level)
        supervisor.spawn(run_dir, name, role, robot_id, command)

    if host.router:
        router = RouterOptions(transport=TransportSettings(listen=host.listen, credentials=secure))
        spawn("router", "router", None, router)
        for endpoint in host.listen:
            if not wait_for_listener(port_of(endpoint)):
                log.error("the router is not listening on %s after 30 s", endpoint)
    transport = host_transport(plan, host, secure)
    if host.world:
        world = WorldOptions(
            run=plan.run,
            settings_path=settings_path,
            runs_dir=runs_dir,
            transport=host_transport(plan, host, secure, world=True),
            pace_hz=plan.pace,
        )
        spawn("world", "world", None, world)
        if not host.router:
            for endpoint in host.listen:
                wait_for_listener(port_of(endpoint))
    for robot_id in host.robots:
        role: Role = "leader" if robot_id == plan.game.leader_id else "follower"
        robot = RobotOptions(
            robot_id=robot_id,
            role=role,
            leader_id=plan.game.leader_id,
            run=plan.run,
            transport=transport,
        )
        spawn(robot_id, robot.role, robot_id, robot)
    return supervisor.children


def port_of(endpoint: str) -> int:
    return int(endpoint.rsplit(":", 1)[1])


def wait_for_troupe(
    plan: LaunchPlan,
    host: HostPlan,
    supervisor: Supervisor,
    *,
    timeout_secs: float,
    secure: Path | None = None,
) -> list[str] | None:
    """Watch the bus until every robot and the world hold a token; the ids still missing, or
    None if this host's processes ended first (a short run can be over before the watcher's
    session has met the others: `share_played` then tells whether they played it)."""
    from bus.session import BusUnavailable, ZenohBus

    expected = {*plan.game.robot_ids, "world"}
    present: set[str] = set()
    complete = threading.Event()
    lock = threading.Lock()

    def on_presence(key: str, alive: bool) -> None:
        robot_id = key.split("/")[-2]
        with lock:
            (present.add if alive else present.discard)(robot_id)
            if expected <= present:
                complete.set()

    deadline = time.monotonic() + timeout_secs
    workers = [c for c in supervisor.children if c.role != "router"]

    def share_ended() -> bool:
        ended = bool(workers) and not any(c.running() for c in workers)
        return ended or supervisor.interrupted.is_set()

    # Short connection attempts, so that a run over before the watcher met the router (which
    # then stops) ends the wait instead of a minute-long attempt.
    transport = watch_transport(plan, host, secure).model_copy(
        update={"connect_timeout_ms": WATCH_CONNECT_MS}
    )
    while time.monotonic() < deadline:
        try:
            with ZenohBus(transport) as bus:
                bus.watch_presence(keys.alive(plan.run, keys.ANY) + "/*", on_presence)
                while not complete.wait(POLL_SECS) and time.monotonic() < deadline:
                    if share_ended():
                        return None
                break
        except BusUnavailable:
            if share_ended():
                return None
    with lock:
        return sorted(expected - present)


def share_played(supervisor: Supervisor) -> bool:
    """Every process of this host's share ended with 0: a robot does only after the world
    started it (so after the whole troupe was present), the world only after its run."""
    workers = [c for c in supervisor.children if c.role != "router"]
    return bool(workers) and all(c.process.poll() == 0 for c in workers)


def serve_until_world_leaves(
    plan: LaunchPlan, host: HostPlan, supervisor: Supervisor, *, secure: Path | None = None
) -> None:
    """A host with only a router serves the troupe until the world has come and gone (the
    run is over) or an ending signal comes."""
    watched = keys.alive(plan.run, "world") + "/*"
    serve_until_gone(watch_transport(plan, host, secure), watched, supervisor)


def serve_until_gone(transport: TransportSettings, key: str, supervisor: Supervisor) -> None:
    """Until a presence token on `key` has come and gone, or an ending signal comes."""
    from bus.session import ZenohBus

    seen, left = threading.Event(), threading.Event()

    def on_presence(key: str, alive: bool) -> None:
        if alive:
            seen.set()
        elif seen.is_set():
            left.set()

    with ZenohBus(transport) as bus:
        bus.watch_presence(key, on_presence)
        while not left.wait(POLL_SECS) and not supervisor.interrupted.is_set():
            pass


def supervise_host(supervisor: Supervisor) -> int:
    """Until every local process has exited: a signal stops them, a failure stops the others."""
    workers = [c for c in supervisor.children if c.role != "router"]
    while any(c.running() for c in workers):
        failed = [c for c in workers if c.process.poll() not in (None, 0)]
        if supervisor.interrupted.is_set() or failed:
            break
        supervisor.wait_on(workers)
    routers = [c for c in supervisor.children if c.role == "router"]
    signal_children(routers, signal.SIGTERM)
    end_children(supervisor.children)
    return supervisor.exit_code()
