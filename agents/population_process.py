"""A population robot's process: its main and its command, run by
`python -m agents population-robot` and `talkbots population-robot`."""

from __future__ import annotations

import threading
import time
from typing import Any

import click

from agents.checkpoint import remove_orphans
from agents.clock import WALL_CLOCK
from agents.keeping import RobotCheckpoints
from bus import keys
from bus.keys import new_instance
from bus.lifecycle import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, exit_now_if_stuck, on_signals
from bus.session import ZenohBus
from schemas.command_line import model_options
from schemas.population import PopulationSettings
from schemas.population_processes import PopulationRobotOptions
from schemas.processes import process_options

#: After its last game a robot stays until arena 0, which collects the final tables, leaves.
LINGER_SECS = 20.0
#: A robot missing an arena's answer about its past games asks again this often.
ASK_AGAIN_SECS = 2.0
#: Checkpoints after a game, at most this often: a restarted robot learns the games since
#: from the arenas' histories. Every 0.5 s, 32 robots wrote (and synced) 64 a second, a fifth
#: of a robot's Python time.
CHECKPOINT_MIN_SECS = 5.0


def population_robot_main(options: PopulationRobotOptions) -> int:
    from agents.population_node import PopulationRobotNode

    settings = PopulationSettings.model_validate_json(options.settings_path.read_bytes())
    interrupted = threading.Event()
    arena_left = threading.Event()
    with ZenohBus(options.transport) as bus:
        checkpoints = None
        if options.checkpoint_dir is not None:
            options.checkpoint_dir.mkdir(parents=True, exist_ok=True)
            remove_orphans(options.checkpoint_dir)
            checkpoints = RobotCheckpoints(
                options.checkpoint_dir,
                f"r{options.index}",
                every=1,
                min_secs=CHECKPOINT_MIN_SECS,
                clock=WALL_CLOCK,
                where=f"run {options.run} robot r{options.index}",
            )
        node = PopulationRobotNode(
            bus,
            settings,
            run=options.run,
            index=options.index,
            instance=new_instance(),
            checkpoints=checkpoints,
        )

        def stop() -> None:
            interrupted.set()
            node.stopped.set()

        on_signals(stop)

        def on_presence(key: str, alive: bool) -> None:
            if not alive:
                arena_left.set()

        bus.watch_presence(keys.alive(options.run, "arena-0"), on_presence)
        node.connect()
        node.say_here()  # a restarted robot: the turn it missed, if an arena awaits it
        deadline = time.monotonic() + options.start_timeout_secs + settings.rounds * 10.0
        while not node.stopped.wait(ASK_AGAIN_SECS):
            if time.monotonic() > deadline:
                return exit_now_if_stuck(bus, EXIT_FAILED)
            node.ask_again()
        if interrupted.is_set():
            return exit_now_if_stuck(bus, EXIT_INTERRUPTED)
        arena_left.wait(LINGER_SECS)
    return exit_now_if_stuck(bus, EXIT_OK)


@click.command("population-robot")
@model_options(PopulationRobotOptions)
@click.pass_context
def population_robot(context: click.Context, /, **flags: Any) -> None:
    """A robot of a population: a speaker and a hearer table for life."""
    options = process_options(PopulationRobotOptions, flags, identity=lambda o: f"r{o.index}")
    context.exit(population_robot_main(options))
