"""The world process: its main (read the settings, open the bus and the log, wait for the
troupe, play, write the summary) and its command, run by `python -m world world` and
`talkbots world`."""

from __future__ import annotations

import json
import logging
import threading
from pathlib import Path
from typing import Any

import click
from pydantic import ValidationError

from bus.lifecycle import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, exit_now_if_stuck, on_signals
from bus.session import ZenohBus
from schemas.command_line import FlagError, model_options
from schemas.flags import describe
from schemas.processes import WorldOptions, process_options
from schemas.settings import GameSettings

log = logging.getLogger("talkbots.process")


def world_main(options: WorldOptions, settings: GameSettings) -> int:
    from world.node import WorldNode

    run, run_dir, start_timeout_secs = options.run, options.run_dir, options.start_timeout_secs
    run_dir.mkdir(parents=True, exist_ok=True)
    resumed = read_log_for_resume(run_dir / "log.jsonl") if options.resume else []
    with (
        ZenohBus(options.transport) as bus,
        (run_dir / "log.jsonl").open("a" if options.resume else "w", encoding="utf-8") as log_file,
    ):
        node = WorldNode.from_options(bus, options, settings, log_file=log_file, resumed=resumed)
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
    from world.engines.scalar import first_convergence, relearning_iterations, tables_json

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


def read_settings(path: Path) -> GameSettings:
    """The game a world or dashboard plays or shows, from its settings file; one line if bad."""
    try:
        return GameSettings.model_validate_json(path.read_bytes())
    except OSError as error:
        raise FlagError(f"{path}: cannot read the run's settings ({error.strerror})") from error
    except ValidationError as error:
        raise FlagError(f"{path}: {describe(error)}") from error


@click.command()
@model_options(WorldOptions)
@click.pass_context
def world(context: click.Context, /, **flags: Any) -> None:
    """The world process: iteration clock, physics, reinforcement, the run's log."""
    options = process_options(WorldOptions, flags, identity="world")
    context.exit(world_main(options, read_settings(options.settings_path)))
