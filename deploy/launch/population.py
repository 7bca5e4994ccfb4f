"""`talkbots population`: A arena processes and N robot processes on this machine, through a
router child or as peers of arena 0, supervised to the end; the run's records from the arenas'
logs, measured as the in-process engine measures them."""

from __future__ import annotations

import contextlib
import json
import logging
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bus.transport import free_port
from deploy.launch.children import (
    Child,
    child_command,
    restart_logged,
    signal_children,
    wait_for_listener,
)
from deploy.launch.local import (
    TroupeRun,
    dashboard_url,
    new_run_id,
    serve_until_closed,
    spawn_dashboard,
)
from deploy.launch.progress import LineCounter
from deploy.launch.supervisor import POLL_SECS, Supervisor
from schemas.population import PopulationSettings, PopulationSummary
from schemas.population_processes import ArenaOptions, PopulationRobotOptions
from schemas.processes import RouterOptions, TroupeOptions
from schemas.transport import TransportSettings
from world.engines.population import PopulationResult, arena_rounds, replayed

log = logging.getLogger("talkbots.launch")
#: After the last round the robots leave once arena 0 has their tables; wait this long for all.
ROBOTS_LEAVE_SECS = 30.0
#: A dashboard saving a recording gets this long to finish it after the last round.
DASHBOARD_DONE_SECS = 30.0


@dataclass
class PopulationRun:
    troupe: TroupeRun
    result: PopulationResult | None
    summary: PopulationSummary | None


def start_population(
    settings: PopulationSettings, options: TroupeOptions, supervisor: Supervisor
) -> TroupeRun:
    run_id = options.run_id or new_run_id(settings.seed)
    run_dir = supervisor.run_dir = options.runs_dir / run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    settings_path = run_dir / "population.json"
    settings_path.write_text(settings.model_dump_json(indent=1), encoding="utf-8")
    troupe = TroupeRun(run_id=run_id, run_dir=run_dir, supervisor=supervisor)
    supervisor.start_robot_starter(run_dir, "population-robot")
    port = free_port()
    secure = None if options.secure is None else options.secure.resolve()
    endpoint = f"{'tls' if secure else 'tcp'}/127.0.0.1:{port}"
    (run_dir / "endpoint").write_text(endpoint + "\n", encoding="utf-8")
    level = options.log_level
    # Secure: every process presents its own certificate (arena-<a>, r<i>) to a router that
    # enforces the folder's access control.
    client = TransportSettings(mode="client", connect=(endpoint,), credentials=secure)
    if options.through_router(settings.robots + settings.arenas):
        router = RouterOptions(transport=TransportSettings(listen=(endpoint,), credentials=secure))
        troupe.spawn("router", "router", None, child_command(router, log_level=level))
        if not wait_for_listener(port):
            log.error("the router is not listening on %s after 30 s", endpoint)
        first = others = client
    else:
        first, others = (
            TransportSettings(listen=(endpoint,)),
            TransportSettings(connect=(endpoint,)),
        )
    for arena in range(settings.arenas):
        arena_options = ArenaOptions(
            run=run_id,
            arena=arena,
            settings_path=settings_path,
            runs_dir=options.runs_dir,
            transport=first if arena == 0 else others,
            action_timeout_secs=options.action_timeout_secs,
            start_timeout_secs=options.start_timeout_secs,
            pace_hz=options.pace_hz,
            observers=0 if options.dashboard_mode == "none" else 1,
        )
        troupe.spawn(f"arena-{arena}", "arena", None, child_command(arena_options, log_level=level))
        if arena == 0 and first.listen and not wait_for_listener(port):
            log.error("arena 0 is not listening on %s after 30 s", endpoint)
    for index in range(settings.robots):
        robot = PopulationRobotOptions(
            run=run_id,
            index=index,
            settings_path=settings_path,
            transport=others,
            start_timeout_secs=options.start_timeout_secs,
            checkpoint_dir=run_dir / "checkpoints",
        )
        troupe.spawn(f"r{index}", "robot", f"r{index}", child_command(robot, log_level=level))
    spawn_dashboard(troupe, options, settings_path, others, run_dir / "run.rrd", population=True)
    return troupe


def supervise_population(
    troupe: TroupeRun,
    on_progress: Callable[[int], None] | None = None,
    *,
    restart_policy: str = "never",
    max_restarts: int = 3,
) -> None:
    """Until every arena has ended. A process that dies is restarted (restart_policy
    "on-failure", up to max_restarts times each: an arena takes the run up from its log, a
    robot from its checkpoint) or ends them all ("never"), as a signal does."""
    supervisor = troupe.supervisor
    arenas = [c for c in troupe.children if c.role == "arena"]
    progress = LineCounter(troupe.run_dir / "arena-0.jsonl")
    while any(a.running() for a in arenas) or _restarted(
        troupe, arenas, restart_policy, max_restarts
    ):
        if supervisor.interrupted.is_set():
            signal_children(troupe.children, signal.SIGTERM)
            break
        _restarted(troupe, troupe.children, restart_policy, max_restarts)
        if on_progress is not None:
            on_progress(progress.count())
        supervisor.wait_on(arenas, POLL_SECS)


def _restarted(troupe: TroupeRun, children: list[Child], policy: str, max_restarts: int) -> bool:
    """Restart those of `children` that died (or fail the run for them); True if any was."""
    supervisor, any_restarted = troupe.supervisor, False
    for child in children:
        code = child.process.poll()
        if code in (None, 0) or supervisor.interrupted.is_set():
            continue
        if policy != "never" and len(child.restarts) < max_restarts:
            restart_logged(child, code, max_restarts, resume=child.role == "arena")
            any_restarted = True
        elif supervisor.failure is None:
            supervisor.fail(f"{child.name} (pid {child.pid}) exited with {code}")
            signal_children(troupe.children, signal.SIGTERM)
    return any_restarted


def play_population_distributed(
    settings: PopulationSettings,
    options: TroupeOptions,
    *,
    on_progress: Callable[[int], None] | None = None,
) -> PopulationRun:
    with Supervisor(options.runs_dir, who="population") as supervisor:
        started = time.perf_counter()
        troupe = start_population(settings, options, supervisor)
        if options.dashboard_mode == "web":
            url = dashboard_url(troupe)
            log.warning("dashboard: %s", url or "no viewer URL (see dashboard.log)")
        supervise_population(
            troupe,
            on_progress,
            restart_policy=options.restart_policy,
        )
        wall = time.perf_counter() - started
        if supervisor.failure is None and not supervisor.interrupted.is_set():
            # The robots leave once arena 0 has their tables: wait for them, by PID.
            deadline = time.monotonic() + ROBOTS_LEAVE_SECS
            for child in troupe.children:
                if child.role == "robot":
                    # Not in time: the supervisor ends it on leaving, by PID.
                    with contextlib.suppress(subprocess.TimeoutExpired):
                        child.process.wait(timeout=max(0.1, deadline - time.monotonic()))
            watching = troupe.child("dashboard")
            if watching is not None:
                see_dashboard_out(troupe, watching, web=options.dashboard_mode == "web")
    rounds = arena_rounds(troupe.run_dir, settings)
    if not rounds:
        return PopulationRun(troupe, None, None)
    result = replayed(settings, rounds)
    result.wall_seconds = play_seconds(troupe.run_dir, settings) or wall
    summary = result.summary().model_copy(
        update={
            "outcome": outcome(supervisor.how(), len(rounds) == settings.rounds),
            "processes": tuple(
                {
                    "name": c.name,
                    "pid": c.pid,
                    "role": c.role,
                    "id": c.robot_id or c.name,
                    "exit_code": c.process.returncode,
                }
                for c in troupe.children
            ),
        }
    )
    (troupe.run_dir / "summary.json").write_text(
        summary.model_dump_json(indent=1), encoding="utf-8"
    )
    return PopulationRun(troupe, result, summary)


def see_dashboard_out(troupe: TroupeRun, dashboard: Child, *, web: bool) -> None:
    """A saving dashboard finishes its recording; a web one keeps serving until a signal."""
    if web:
        serve_until_closed(troupe, dashboard)
        return
    with contextlib.suppress(subprocess.TimeoutExpired):
        dashboard.process.wait(timeout=DASHBOARD_DONE_SECS)


def play_seconds(run_dir: Path, settings: PopulationSettings) -> float | None:
    """The longest an arena took from its first round to its last (start-up left out)."""
    spent = []
    for arena in range(settings.arenas):
        path = run_dir / f"arena-{arena}-counters.json"
        if path.exists():
            spent.append(float(json.loads(path.read_text()).get("play_seconds", 0.0)))
    return max(spent) if spent else None


def outcome(how: str, every_round: bool) -> str:
    """completed (every round played, every process well), failed, or signal (interrupted)."""
    if how == "completed" and not every_round:
        return "failed"
    return how
