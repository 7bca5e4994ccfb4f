"""The mains of the robot and world processes: parse, build, open the bus, compose, loop."""

from __future__ import annotations

import json
import logging
import os
import signal
import threading
import time
import uuid
from pathlib import Path
from types import FrameType
from typing import Any

from agents.checkpoint import remove_orphans
from agents.node import RobotNode, Role
from bus.session import ZenohBus
from schemas.settings import GameSettings
from schemas.transport import TransportSettings

log = logging.getLogger("talkbots.process")

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130
#: A robot told to stop waits this long for the last reinforcement before it stops anyway.
STOP_GRACE_SECS = 2.0
#: A follower acts on silence when its iteration's transmission has not come in this long:
#: long enough for TCP to retransmit through 20% loss (seen up to 2.5 s), short enough that its
#: action still reaches the world within the world's default 10 s action timeout.
RADIO_TIMEOUT_SECS = 5.0
#: A robot whose world has left waits this long for it (a restart, a healed partition).
WORLD_GRACE_SECS = 30.0
#: A stopped robot waits this long for the world to acknowledge its final messages, saying
#: them again every FINALS_RESEND_SECS: leaving at once could take them with it (seen under
#: 20% loss, where a robot's final status missed the world's 15 s wait).
FINALS_ACK_SECS = 10.0
FINALS_RESEND_SECS = 1.0


def new_instance() -> str:
    return uuid.uuid4().hex[:12]


def on_signals(callback: Any) -> None:
    def handler(signum: int, frame: FrameType | None) -> None:
        callback()

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def exit_now_if_stuck(bus: ZenohBus, code: int) -> int:
    """A session that would not close keeps the interpreter from exiting; leave anyway."""
    if not bus.closed_cleanly:
        logging.shutdown()
        os._exit(code)
    return code


def robot_main(
    *,
    robot_id: str,
    role: Role,
    run: str,
    transport: TransportSettings,
    start_timeout_secs: float,
    snapshot_every: int,
    checkpoint_dir: Path | None = None,
    checkpoint_every: int = 10,
    checkpoint_min_secs: float = 0.0,
) -> int:
    stop = threading.Event()
    if checkpoint_dir is not None:
        checkpoint_dir.mkdir(parents=True, exist_ok=True)
        remove_orphans(checkpoint_dir)
    on_signals(stop.set)
    with ZenohBus(transport) as bus:
        node = RobotNode(
            bus=bus,
            run=run,
            robot_id=robot_id,
            role=role,
            instance=new_instance(),
            snapshot_every=snapshot_every,
            checkpoint_dir=checkpoint_dir,
            checkpoint_every=checkpoint_every,
            checkpoint_min_secs=checkpoint_min_secs,
        )
        node.connect()
        node.log.info("present (pid %d), waiting for the world", os.getpid())
        deadline = time.monotonic() + start_timeout_secs
        code = EXIT_OK
        while not node.stopped.is_set():
            if stop.is_set():
                node.log.info("interrupted")
                code = EXIT_INTERRUPTED
                break
            if node.brain is None and time.monotonic() > deadline:
                node.log.error("no start from the world within %.0f s", start_timeout_secs)
                code = EXIT_FAILED
                break
            if node.role == "follower":
                node.expire_silent_transmissions(timeout_secs=RADIO_TIMEOUT_SECS)
            if node.stop_overdue(grace_secs=STOP_GRACE_SECS):
                node.force_stop()
            if node.world_gone(grace_secs=WORLD_GRACE_SECS):
                node.force_stop(f"the world has been gone {WORLD_GRACE_SECS:.0f} s")
            node.stopped.wait(0.2)
        if code == EXIT_OK:
            wait_for_acknowledgement(node, stop)
    return exit_now_if_stuck(bus, code)


def wait_for_acknowledgement(node: RobotNode, interrupted: threading.Event) -> None:
    deadline = time.monotonic() + FINALS_ACK_SECS
    while not node.acknowledged.wait(FINALS_RESEND_SECS):
        if interrupted.is_set() or not node.world_present() or time.monotonic() > deadline:
            if node.world_present() and not interrupted.is_set():
                node.log.warning("the world never acknowledged my final messages")
            return
        node.resend_finals()


def world_main(
    *,
    settings: GameSettings,
    run: str,
    run_dir: Path,
    transport: TransportSettings,
    action_timeout_secs: float,
    start_timeout_secs: float,
    pace_hz: float | None,
    observers: int = 0,
    absent: str = "pause",
    absent_timeout_secs: float = 60.0,
    resume: bool = False,
) -> int:
    from world.node import WorldNode

    run_dir.mkdir(parents=True, exist_ok=True)
    resumed = read_log_for_resume(run_dir / "log.jsonl") if resume else []
    with (
        ZenohBus(transport) as bus,
        (run_dir / "log.jsonl").open("a" if resume else "w", encoding="utf-8") as log_file,
    ):
        node = WorldNode(
            bus=bus,
            settings=settings,
            run=run,
            instance=new_instance(),
            log_file=log_file,
            action_timeout_secs=action_timeout_secs,
            pace_hz=pace_hz,
            observers=observers,
            absent=absent,
            absent_timeout_secs=absent_timeout_secs,
            resumed=resumed,
        )
        interrupted = threading.Event()

        def interrupt() -> None:
            interrupted.set()
            node._stop_requested.set()
            with node._changed:
                node._changed.notify_all()

        on_signals(interrupt)
        node.connect()
        if not node.wait_for_troupe(start_timeout_secs):
            missing = [r for r in node.troupe.expected if r not in node.troupe.ready]
            log.error(
                "[run %s world it 0] troupe incomplete after %.0f s: %s not ready",
                run,
                start_timeout_secs,
                ", ".join(missing),
            )
            node.finish(wait_secs=1.0)
            write_summary(run_dir, node, None, bus, reason="troupe incomplete")
            return exit_now_if_stuck(bus, EXIT_INTERRUPTED if interrupted.is_set() else EXIT_FAILED)
        outcome = node.play()
        write_summary(run_dir, node, outcome, bus, reason=outcome.reason)
    code = (
        EXIT_OK
        if outcome.completed
        else (EXIT_INTERRUPTED if interrupted.is_set() else EXIT_FAILED)
    )
    return exit_now_if_stuck(bus, code)


def read_log_for_resume(path: Path) -> list[dict[str, Any]]:
    """The entries of a run's log, for a world that takes the run up; a torn last line (the
    old world killed mid-write) is cut off the file, so the log stays one entry per line."""
    if not path.exists():
        return []
    entries: list[dict[str, Any]] = []
    good_bytes = 0
    with path.open("rb") as lines:
        for line in lines:
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                log.warning("cutting a torn last line off %s", path)
                break
            if entry.get("iteration") != len(entries) + 1:
                break
            entries.append(entry)
            good_bytes += len(line)
    with path.open("r+b") as file:
        file.truncate(good_bytes)
    return entries


def latency_percentiles(latencies: list[float]) -> dict[str, float] | None:
    if not latencies:
        return None
    ordered = sorted(latencies)
    return {
        "p50": 1000 * ordered[len(ordered) // 2],
        "p99": 1000 * ordered[int(0.99 * (len(ordered) - 1))],
        "max": 1000 * ordered[-1],
    }


def write_summary(run_dir: Path, node: Any, outcome: Any, bus: ZenohBus, *, reason: str) -> None:
    from world.engine import first_convergence, relearning_iterations, tables_json

    settings: GameSettings = node.settings
    records = outcome.records if outcome is not None else []
    summary = {
        "run": node.run,
        "settings": settings.model_dump(mode="json"),
        "outcome": reason,
        "iterations_run": len(records),
        "convergence_iteration": first_convergence(settings, records),
        "relearning_iterations": relearning_iterations(settings, records),
        "iterations_per_second": (outcome.played / outcome.wall_seconds)
        if outcome is not None and outcome.wall_seconds > 0
        else None,
        "wall_seconds": outcome.wall_seconds if outcome is not None else None,
        "lexicon": node.lexicon(),
        "tables": tables_json(node.tables),
        "world_counters": dict(node.counters),
        "paused_seconds": round(node.paused_secs, 3),
        "messages": {"world": bus.counters.as_dict()},
        "robot_counters": {r: dict(s.counters) for r, s in node.troupe.statuses.items()},
        "radio": {"links": node.radio_links()},
        "troupe_ready_at": node.ready_at,
        "iteration_latency_ms": latency_percentiles(node.latencies),
        "world_cpu_seconds": round(node.cpu_seconds, 3),
    }
    path = run_dir / "summary.json"
    path.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
