"""`talkbots launch PLAN --host NAME`: start one host's share of a troupe described by a plan."""

from __future__ import annotations

import contextlib
import logging
import signal
import subprocess
import threading
import time
from pathlib import Path

from bus import keys
from deploy.launch import (
    Child,
    TroupeRun,
    cli_command,
    ctrl_c_caught,
    end_troupe,
    spawn,
    wait_for_listener,
)
from schemas.plan import HostPlan, LaunchPlan
from schemas.settings import robot_ids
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


def host_transport(plan: LaunchPlan, host: HostPlan, secure: Path | None = None) -> list[str]:
    """Transport flags for the processes of one host (other than its router)."""
    has_router = any(h.router for h in plan.hosts)
    credentials = [] if secure is None else ["--secure", str(secure)]
    if host.router:
        connect = [f for e in host.listen for f in ("--connect", local(e))]
        return ["--mode", "client", *connect, *credentials]
    if has_router:
        connect = [f for e in host.connect for f in ("--connect", e)]
        return ["--mode", "client", *connect, *credentials]
    if host.world:
        return [*(f for e in host.listen for f in ("--listen", e))]
    return [*(f for e in host.connect for f in ("--connect", e))]


def watch_transport(
    plan: LaunchPlan, host: HostPlan, secure: Path | None = None
) -> TransportSettings:
    flags = host_transport(plan, host)
    if host.world and "--listen" in flags:  # peer world on this host: watch it from beside
        return TransportSettings(connect=tuple(local(e) for e in host.listen))
    connect = tuple(flags[i + 1] for i, f in enumerate(flags) if f == "--connect")
    return TransportSettings(
        mode="client" if "client" in flags else "peer",
        connect=connect,
        credentials=secure,
        identity="launcher",
    )


def start_host(
    plan: LaunchPlan, host: HostPlan, *, runs_dir: Path, log_level: str, secure: Path | None = None
) -> TroupeRun:
    run_dir = runs_dir / plan.run
    run_dir.mkdir(parents=True, exist_ok=True)
    settings_path = run_dir / "settings.json"
    settings_path.write_text(plan.game.model_dump_json(indent=1) + "\n", encoding="utf-8")
    troupe = TroupeRun(run_id=plan.run, run_dir=run_dir)
    if host.router:
        listen = [f for e in host.listen for f in ("--listen", e)]
        if secure is not None:
            listen += ["--secure", str(secure)]
        spawn(troupe, "router", "router", None, cli_command("router", *listen, log_level=log_level))
        for endpoint in host.listen:
            port = int(endpoint.rsplit(":", 1)[1])
            if not wait_for_listener(port):
                log.error("the router is not listening on %s after 30 s", endpoint)
    transport = host_transport(plan, host, secure)
    if host.world:
        world = [
            "world",
            "--run",
            plan.run,
            "--settings",
            str(settings_path),
            "--runs-dir",
            str(runs_dir),
            *transport,
            *([] if plan.pace is None else ["--pace", str(plan.pace)]),
        ]
        spawn(troupe, "world", "world", None, cli_command(*world, log_level=log_level))
        if not host.router:
            for endpoint in host.listen:
                wait_for_listener(int(endpoint.rsplit(":", 1)[1]))
    for robot_id in host.robots:
        role = "leader" if robot_id == "leader" else "follower"
        robot = ["robot", "--id", robot_id, "--role", role, "--run", plan.run, *transport]
        spawn(troupe, robot_id, role, robot_id, cli_command(*robot, log_level=log_level))
    return troupe


def wait_for_troupe(
    plan: LaunchPlan,
    host: HostPlan,
    troupe: TroupeRun,
    *,
    timeout_secs: float,
    secure: Path | None = None,
) -> list[str] | None:
    """Watch the bus until every robot and the world hold a token; the ids still missing, or
    None if this host's processes ended first (a short run can be over before the watcher's
    session has met the others)."""
    from bus.session import BusUnavailable, ZenohBus

    expected = {*robot_ids(plan.game.robots), "world"}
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
    workers = [c for c in troupe.children if c.role != "router"]

    def share_ended() -> bool:
        return bool(workers) and all(c.process.poll() is not None for c in workers)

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


def serve_until_world_leaves(
    plan: LaunchPlan, host: HostPlan, *, stop: threading.Event, secure: Path | None = None
) -> None:
    """A host with only a router serves the troupe until the world has come and gone (the
    run is over) or `stop` is set (Ctrl-C)."""
    from bus.session import ZenohBus

    seen = threading.Event()

    def on_presence(key: str, alive: bool) -> None:
        if alive:
            seen.set()
        elif seen.is_set():
            stop.set()

    with ZenohBus(watch_transport(plan, host, secure)) as bus:
        bus.watch_presence(keys.alive(plan.run, "world") + "/*", on_presence)
        stop.wait()


def supervise_host(troupe: TroupeRun) -> int:
    """Until every local process has exited: Ctrl-C stops them, a failure stops the others."""
    with ctrl_c_caught() as interrupted:
        workers = [c for c in troupe.children if c.role != "router"]
        while any(c.process.poll() is None for c in workers):
            failed = [c for c in workers if c.process.poll() not in (None, 0)]
            if interrupted.is_set() or failed:
                break
            with contextlib.suppress(subprocess.TimeoutExpired):
                next(c for c in workers if c.process.poll() is None).process.wait(POLL_SECS)
        routers: list[Child] = [c for c in troupe.children if c.role == "router"]
        for router in routers:
            with contextlib.suppress(ProcessLookupError):
                router.process.send_signal(signal.SIGTERM)
        end_troupe(troupe)
    if interrupted.is_set():
        return 130
    return 0 if all(c.process.returncode == 0 for c in troupe.children) else 1
