"""`talkbots run`: one experiment, in this process or as a troupe of processes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from deploy.cli.game_flags import game_options
from deploy.cli.output import wide_console, write_json
from schemas.command_line import from_flags, model_options
from schemas.processes import TroupeOptions
from schemas.runfiles import RunFolder
from schemas.settings import GameSettings


def in_process_document(settings: GameSettings) -> tuple[dict[str, Any], Any]:
    from world.engines.scalar import lexicon, play, tables

    result = play(settings)
    document = {
        "settings": settings.model_dump(mode="json"),
        "records": [r.as_json() for r in result.records],
        "convergence_iteration": result.convergence_iteration,
        "relearning_iterations": result.relearning_iterations,
        "lexicon": lexicon(result.troupe),
        "tables": tables(result.troupe),
    }
    return document, result


@click.command()
@click.option("--in-process", is_flag=True, help="Run the whole troupe in this process.")
@click.option(
    "--json",
    "json_path",
    type=click.Path(path_type=Path),
    default=None,
    help="Write settings, records, convergence, lexicon and tables here.",
)
@model_options(TroupeOptions)
@game_options(default_iterations=100, default_seed=7)
@click.pass_context
def run(
    context: click.Context,
    /,
    settings: GameSettings,
    in_process: bool,
    json_path: Path | None,
    **flags: Any,
) -> None:
    """Run one experiment and print it as the paper's Table 1, then the learned lexicon.

    Without --in-process: the world and one process per robot, over zenoh on this machine.
    """
    from deploy.watch.trace import print_run

    options = from_flags(TroupeOptions, flags)
    if in_process:
        document, result = in_process_document(settings)
        print_run(
            wide_console(),
            settings,
            result.records,
            convergence=document["convergence_iteration"],
            relearning=document["relearning_iterations"],
            lexicon=document["lexicon"],
        )
        if json_path is not None:
            write_json(json_path, document)
        return
    context.exit(run_distributed(settings, options, json_path=json_path))


def run_distributed(
    settings: GameSettings, options: TroupeOptions, *, json_path: Path | None = None
) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from deploy import launch
    from deploy.watch.trace import print_run

    console = Console(stderr=True)
    with launch.Supervisor(options.runs_dir, who="run") as supervisor:
        troupe = launch.start_troupe(settings, options, supervisor)
        console.print(
            f"run {troupe.run_id}: world and {settings.robots} robot processes "
            f"(logs in {troupe.run_dir})"
        )
        if options.dashboard_mode == "web":
            url = launch.dashboard_url(troupe)
            console.print(f"dashboard: {url}" if url else "dashboard: no viewer URL (see its log)")
        with Progress(console=console, transient=True) as progress:
            bar = progress.add_task("iterations", total=settings.iterations)
            launch.supervise(
                troupe,
                on_progress=lambda n: progress.update(bar, completed=n),
                keep_serving=options.dashboard_mode == "web",
                restart_policy=options.restart_policy,
            )
    summary = launch.finish_summary(troupe)
    records = launch.read_records(troupe.run_dir)
    if records and summary.lexicon is not None:
        print_run(
            wide_console(),
            settings,
            records,
            convergence=summary.convergence_iteration,
            relearning=summary.relearning_iterations,
            lexicon=summary.lexicon,
        )
    rate = summary.iterations_per_second
    console.print(
        f"{len(records)} iterations"
        + (f" at {rate:,.0f} iterations/s" if rate else "")
        + f"; summary in {RunFolder(troupe.run_dir).summary}"
    )
    if troupe.failure:
        console.print(f"stopped: {troupe.failure}")
    if options.dashboard_mode == "save":
        console.print(
            f"dashboard: `rerun {RunFolder(troupe.run_dir).recording}` opens the recording"
        )
    if json_path is not None:
        launch.write_run_json(json_path, summary, records)
    return launch.exit_code(troupe)
