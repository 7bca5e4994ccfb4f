"""An arena process of a distributed population: its main and its command, run by
`python -m world arena` and `talkbots arena`."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Any

import click
from pydantic import ValidationError

from bus.lifecycle import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    exit_now_if_stuck,
    on_signals,
)
from bus.session import ZenohBus
from schemas.command_line import FlagError, model_options
from schemas.flags import describe
from schemas.population import PopulationSettings
from schemas.population_processes import ArenaOptions
from schemas.processes import process_options

log = logging.getLogger("talkbots.arena")

#: Arena 0 waits this long for the robots' final tables.
TABLES_SECS = 15.0


def read_population(path: Path) -> PopulationSettings:
    try:
        return PopulationSettings.model_validate_json(path.read_bytes())
    except OSError as error:
        raise FlagError(
            f"{path}: cannot read the population's settings ({error.strerror})"
        ) from error
    except ValidationError as error:
        raise FlagError(f"{path}: {describe(error)}") from error


def arena_main(options: ArenaOptions, settings: PopulationSettings) -> int:
    from world.arena_node import ArenaNode

    options.run_dir.mkdir(parents=True, exist_ok=True)
    log_path = options.run_dir / f"arena-{options.arena}.jsonl"
    logged = []
    if options.resume and log_path.exists():
        # A line torn by the kill is not a round played: it is played again.
        for line in log_path.read_text(encoding="utf-8").splitlines():
            try:
                logged.append(json.loads(line))
            except json.JSONDecodeError:
                break
        log_path.write_text("".join(json.dumps(entry) + "\n" for entry in logged))
    mode = "a" if options.resume else "w"
    with ZenohBus(options.transport) as bus, log_path.open(mode, encoding="utf-8") as log_file:
        node = ArenaNode(
            bus,
            settings,
            run=options.run,
            arena=options.arena,
            log_file=log_file,
            action_timeout_secs=options.action_timeout_secs,
            logged=logged,
            observers=options.observers,
        )
        on_signals(node.stopping.set)
        node.connect()
        if not node.wait_for_everyone(options.start_timeout_secs):
            log.error(
                "[run %s arena %d] not everyone came in %.0f s",
                options.run,
                options.arena,
                options.start_timeout_secs,
            )
            return exit_now_if_stuck(bus, EXIT_FAILED)
        began = time.perf_counter()
        try:
            node.play(pace_hz=options.pace_hz)
        except ValueError as error:  # a log to resume from that is not this population's
            log.error("[run %s arena %d] %s", options.run, options.arena, error)
            return exit_now_if_stuck(bus, EXIT_FAILED)
        if node.stopping.is_set():
            return exit_now_if_stuck(bus, EXIT_INTERRUPTED)
        played_for = time.perf_counter() - began
        log_file.flush()
        own = log_path.read_text(encoding="utf-8").splitlines()
        if options.arena != 0:
            node.send_log(own, linger_secs=TABLES_SECS + 5.0)
        else:
            logs = node.collect_logs(own, TABLES_SECS)
            gathered = options.run_dir / "rounds.jsonl"
            gathered.write_text(
                "".join(line + "\n" for arena in sorted(logs) for line in logs[arena]),
                encoding="utf-8",
            )
        if options.arena == 0:
            tables = node.collect_tables(TABLES_SECS)
            (options.run_dir / "tables.json").write_text(
                json.dumps({str(r): t.model_dump(mode="json") for r, t in sorted(tables.items())}),
                encoding="utf-8",
            )
        counters = options.run_dir / f"arena-{options.arena}-counters.json"
        spent = {
            "arena": dict(node.counters),
            "messages": bus.counters.as_dict(),
            "play_seconds": played_for,
        }
        counters.write_text(json.dumps(spent), encoding="utf-8")
    return exit_now_if_stuck(bus, EXIT_OK)


@click.command()
@model_options(ArenaOptions)
@click.pass_context
def arena(context: click.Context, /, **flags: Any) -> None:
    """An arena of a population: its games, reinforcement and migrants."""
    options = process_options(ArenaOptions, flags, identity=lambda o: f"arena-{o.arena}")
    context.exit(arena_main(options, read_population(options.settings_path)))
