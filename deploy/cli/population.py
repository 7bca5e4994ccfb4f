"""`talkbots population`: N robots in A arenas playing games of K, round after round."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from deploy.cli.output import wide_console, write_json
from schemas.command_line import FlagError, from_flags, model_options
from schemas.population import PopulationSettings, PopulationSummary
from schemas.processes import TroupeOptions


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
    if options.dashboard_mode != "none":
        raise FlagError("population: the dashboard does not show populations yet")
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
    if summary.outcome != "completed":
        raise click.ClickException(f"the run ended {summary.outcome}: see its logs")
    show(summary, result.records[-1].dialects_by_arena)
    if json_path is not None:
        write_json(
            json_path,
            {
                "summary": summary.model_dump(mode="json"),
                "rounds": [record.model_dump(mode="json") for record in result.records],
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
