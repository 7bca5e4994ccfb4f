"""`talkbots population`: N robots in A arenas playing games of K, round after round."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click
from pydantic import ValidationError

from deploy.cli.output import over_seeds, print_convergence, wide_console, write_json
from schemas.command_line import FlagError, from_flags, model_options
from schemas.flags import describe
from schemas.population import PopulationSettings, PopulationSummary
from schemas.processes import TroupeOptions
from schemas.settings import GameSettings
from schemas.task import Task


@click.command()
@model_options(PopulationSettings, ranges=False)
@model_options(TroupeOptions, ranges=False)
@click.option(
    "--in-process",
    is_flag=True,
    help="Play the whole population in this process (the same records as a distributed run).",
)
@click.option("--json", "json_path", type=click.Path(path_type=Path), default=None)
def population(in_process: bool, json_path: Path | None, **flags: Any) -> None:
    """A population of robots playing many games at once in arenas, migrating between them."""
    from rich.console import Console
    from rich.progress import Progress

    from deploy.launch.population import play_population_distributed
    from world.engines.population import play_population

    settings = from_flags(PopulationSettings, flags)
    options = from_flags(TroupeOptions, flags)
    if options.dashboard_mode != "none" and in_process:
        raise FlagError(
            "population: --dashboard watches a population's processes, not --in-process"
        )
    if options.secure is not None and in_process:
        raise FlagError("population: --secure is for processes, not --in-process")
    with Progress(console=Console(stderr=True), transient=True) as progress:
        bar = progress.add_task("rounds", total=settings.rounds)
        if in_process:
            result = play_population(
                settings, on_round=lambda record: progress.update(bar, completed=record.round)
            )
            summary = result.summary()
        else:
            played = play_population_distributed(
                settings, options, on_progress=lambda done: progress.update(bar, completed=done)
            )
            if played.result is None or played.summary is None:
                raise click.ClickException(
                    f"run {played.troupe.run_id}: no round was played "
                    f"(logs in {played.troupe.run_dir})"
                )
            result, summary = played.result, played.summary
            click.echo(f"run {played.troupe.run_id}: logs in {played.troupe.run_dir}", err=True)
    show(summary, result.records[-1].dialects_by_arena)
    if summary.outcome == "signal":
        from bus.lifecycle import EXIT_INTERRUPTED

        click.echo("the run was interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    if summary.outcome != "completed":
        raise click.ClickException(f"the run ended {summary.outcome}: see its logs")
    if json_path is not None:
        write_json(
            json_path,
            {
                "summary": summary.model_dump(mode="json"),
                "rounds": [record.model_dump(mode="json") for record in result.records],
                # Per round, per arena: where its robots stood as the round began.
                "stages": result.stages,
            },
        )


def show(summary: PopulationSummary, dialects_by_arena: tuple[int, ...]) -> None:
    from rich.table import Table

    settings = summary.settings
    out = wide_console()
    out.print(
        f"{settings.robots} robots in {settings.arenas} arenas, games of {settings.game_size}, "
        f"migration {settings.migration}, {summary.rounds} rounds, {summary.games} games "
        f"({summary.game_iterations_per_second:,.0f} games/s), learner {settings.learner.name}"
    )
    table = Table("arena", "success", "dialects", "converged at round")
    for arena, success in enumerate(summary.communicative_success_by_arena):
        converged = summary.convergence_round_by_arena[arena]
        table.add_row(
            str(arena), f"{success:.3f}", str(dialects_by_arena[arena]), str(converged or "-")
        )
    table.add_row(
        "all",
        f"{summary.communicative_success:.3f}",
        str(summary.dialects),
        str(summary.convergence_round or "-"),
    )
    out.print(table)
    for lexicon, speakers in summary.lexicons:
        words = ", ".join(f"cue {cue} -> w{word}" for cue, word in enumerate(lexicon))
        out.print(f"{speakers} robots say: {words}")


def sweep_population(
    game: GameSettings,
    seeds: int,
    json_path: Path | None,
    *,
    population: int,
    arenas: int | None,
    game_size: int | None,
    migration: float | None,
) -> None:
    """`talkbots sweep --population N`: the game's flags (words, cues, actions, learner, task)
    are those of the games of K robots."""
    from deploy.experiments.population_sweep import sweep_population as run_sweep
    from schemas.population import PopulationSettings

    size = game_size or 2
    if game.robots != size and game.task != Task.uniform(cues=game.n_cues, robots=game.robots):
        raise FlagError(f"task: lists {game.robots} robots a cue, a game has {size}")
    fields: dict[str, Any] = {
        "robots": population,
        "arenas": arenas or 1,
        "game_size": size,
        "migration": 0.0 if migration is None else migration,
        "rounds": game.iterations,
        "seed": game.seed,
        "cues": game.cues,
        "words": game.words,
        "actions": game.actions,
        "learner": game.learner,
        "task": game.task if game.robots == size else None,
    }
    try:
        settings = PopulationSettings.model_validate(fields)
    except ValidationError as error:
        raise FlagError(describe(error)) from error
    result = over_seeds(seeds, lambda done: run_sweep(settings, seeds, on_progress=done))
    document = result.as_json()
    out = wide_console()
    out.print(
        f"population of {settings.robots} in {settings.arenas} arenas, games of "
        f"{settings.game_size}, migration {settings.migration}, {settings.game.n_words} words, "
        f"learner {settings.learner.name}, {seeds} seeds x {settings.rounds} rounds"
    )
    print_convergence(out, document["convergence"], seeds, "convergence round")
    for what in ("languages", "dialects"):
        spread = ", ".join(f"{n}: {c} seeds" for n, c in document[what].items())
        out.print(f"{what} at the end: {spread}")
    out.print(f"{result.robot_games_per_second:,.0f} robot-games/s ({result.wall_seconds:.2f} s)")
    if json_path is not None:
        write_json(json_path, document)
