"""The world process: its main (read the settings, open the bus and the log, wait for the
troupe, play, write the summary) and its command, run by `python -m world world` and
`talkbots world`."""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from pydantic import ValidationError

from bus.lifecycle import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, exit_now_if_stuck, on_signals
from bus.session import ZenohBus
from bus.transport import with_known_listen
from schemas.command_line import FlagError, model_options
from schemas.flags import describe
from schemas.processes import WorldOptions, process_options
from schemas.runfiles import RunFolder, RunSummary
from schemas.settings import GameSettings

if TYPE_CHECKING:
    from world.node import WorldNode, WorldOutcome

log = logging.getLogger("talkbots.process")


def world_main(options: WorldOptions, settings: GameSettings) -> int:
    from world.node import WorldNode

    run, start_timeout_secs = options.run, options.start_timeout_secs
    folder = RunFolder(options.run_dir)
    folder.path.mkdir(parents=True, exist_ok=True)
    resumed = folder.take_up_log() if options.resume else []
    transport = with_known_listen(options.transport)
    with (
        ZenohBus(transport) as bus,
        folder.log.open("a" if options.resume else "w", encoding="utf-8") as log_file,
    ):
        announce_endpoint(transport.listen, folder, options.endpoint_file)
        node = WorldNode.from_options(bus, options, settings, log_file=log_file, resumed=resumed)
        interrupted = threading.Event()

        def interrupt() -> None:
            interrupted.set()
            node.request_stop()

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
            folder.write_summary(summary_of(node, None, bus, reason="troupe incomplete"))
            return exit_now_if_stuck(bus, EXIT_INTERRUPTED if interrupted.is_set() else EXIT_FAILED)
        outcome = node.play()
        folder.write_summary(summary_of(node, outcome, bus, reason=outcome.reason))
    code = (
        EXIT_OK
        if outcome.completed
        else (EXIT_INTERRUPTED if interrupted.is_set() else EXIT_FAILED)
    )
    return exit_now_if_stuck(bus, code)


def announce_endpoint(listen: tuple[str, ...], folder: RunFolder, extra: Path | None) -> None:
    """Say where robots started by hand connect: on stdout, in the run folder's `endpoint`
    file and, when asked, in another file too."""
    if not listen:
        return  # a client of a router: robots connect to the router
    endpoint = listen[0].replace("0.0.0.0", "127.0.0.1")
    folder.write_endpoint(endpoint)
    if extra is not None:
        try:
            extra.write_text(endpoint + "\n", encoding="utf-8")
        except OSError as error:
            raise FlagError(f"--endpoint-file {extra}: {error.strerror}") from error
    # Printed last: whoever reads the line finds the files written.
    print(f"world listening on {', '.join(listen)}", flush=True)


def latency_percentiles(latencies: list[float]) -> dict[str, float] | None:
    if not latencies:
        return None
    ordered = sorted(latencies)
    return {
        "p50": 1000 * ordered[len(ordered) // 2],
        "p99": 1000 * ordered[int(0.99 * (len(ordered) - 1))],
        "max": 1000 * ordered[-1],
    }


def summary_of(
    node: WorldNode, outcome: WorldOutcome | None, bus: ZenohBus, *, reason: str
) -> RunSummary:
    from world.engines.scalar import first_convergence, relearning_iterations, tables_json

    settings = node.settings
    records = outcome.records if outcome is not None else []
    rate = None
    if outcome is not None and outcome.wall_seconds > 0:
        rate = outcome.played / outcome.wall_seconds
    return RunSummary(
        run=node.run,
        settings=settings,
        outcome=reason,
        iterations_run=len(records),
        convergence_iteration=first_convergence(settings, records),
        relearning_iterations=relearning_iterations(settings, records),
        iterations_per_second=rate,
        wall_seconds=outcome.wall_seconds if outcome is not None else None,
        lexicon=node.lexicon(),
        tables=tables_json(node.tables),
        world_counters=dict(node.counters),
        paused_seconds=round(node.paused_secs, 3),
        messages={"world": bus.counters.as_dict()},
        robot_counters={r: dict(s.counters) for r, s in node.troupe.statuses.items()},
        radio={"links": node.radio_links()},
        troupe_ready_at=node.ready_at,
        iteration_latency_ms=latency_percentiles(node.latencies),
        world_cpu_seconds=round(node.cpu_seconds, 3),
    )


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
