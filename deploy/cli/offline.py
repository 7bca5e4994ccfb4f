"""The commands that read what runs left behind, or list what talkbots knows: `lexicon`,
`check`, `schemas`, `vectors`, `scenarios`, `learners`, `settings`."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from deploy.cli.game_flags import game_options
from deploy.cli.output import wide_console
from schemas.command_line import FlagError
from schemas.settings import GameSettings


@click.command()
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False, exists=True))
def lexicon(run_dir: Path) -> None:
    """Print a run's learned language (runs/<id>) as tables, with its language metrics."""
    from deploy.analysis.check import load_run
    from deploy.analysis.language_metrics import all_metrics
    from deploy.watch.trace import print_lexicon

    try:
        summary, records = load_run(run_dir)
    except ValueError as error:
        raise FlagError(str(error)) from error
    learned = summary.lexicon
    if learned is None:
        raise FlagError(f"{run_dir}: the run has no learned lexicon (it did not finish)")
    console = wide_console()
    print_lexicon(console, learned)
    converged = summary.convergence_iteration
    window = [r for r in records if converged is None or r.iteration > converged] or records
    settings = summary.settings
    # Compositional meanings are (verb, manner) and messages (verb word, modifier word).
    meanings = [settings.utterance_words(r.cue) for r in window]
    messages = [settings.utterance_words(r.word) for r in window]
    metrics = {"communicative_success": sum(r.reinforcement for r in window) / len(window)}
    metrics.update(all_metrics(meanings, messages))
    span = "after convergence" if converged is not None and window is not records else "all"
    if "held_out_success" in learned:
        metrics["held_out_success"] = learned["held_out_success"]
    console.print(f"Language metrics over {len(window)} exchanges ({span}, leader's cue -> word):")
    for name, value in metrics.items():
        console.print(f"  {name:32} {value:.3f}")


def report_audit(run_dir: Path, audit: Any) -> None:
    """Print an audit a line per check; exit 1 if it found anything."""
    for line in audit.passed:
        click.echo(f"ok       {line}")
    for line in audit.skipped:
        click.echo(f"skipped  {line}")
    for line in audit.failed:
        click.echo(f"FAILED   {line}")
    click.echo(f"{run_dir}: {'no findings' if audit.ok else f'{len(audit.failed)} findings'}")
    if not audit.ok:
        sys.exit(1)


@click.command()
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False, exists=True))
def check(run_dir: Path) -> None:
    """Audit a finished run (runs/<id>): every iteration once, reinforcement as the task says,
    table counts equal to updates, radio packets and words accounted for. Exit 1 on a finding."""
    from deploy.analysis.check import audit_run
    from deploy.analysis.population_check import audit_population, is_population_run

    try:
        audit = audit_population(run_dir) if is_population_run(run_dir) else audit_run(run_dir)
    except (ValueError, KeyError) as error:
        raise FlagError(f"{run_dir}: cannot audit it ({error})") from error
    report_audit(run_dir, audit)


@click.command()
def scenarios() -> None:
    """List the scenarios, a line each."""
    from schemas.scenarios import SCENARIOS

    for name, shape in SCENARIOS.items():
        click.echo(f"{name:17} {shape.summary}")


@click.command()
def learners() -> None:
    """List the learners, a line each."""
    from agents.rules import RULES

    for name, rule in RULES.items():
        click.echo(f"{name:13} {rule.summary}")
    click.echo(f"{'holistic':13} compositional scenario: ie, a table row per whole utterance")
    click.echo(
        f"{'compositional':13} compositional scenario: ie, a verb table and a modifier table"
    )


@click.command()
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=None,
    help="Folder to write to (default: the package's schemas/json).",
)
def schemas(out: Path | None) -> None:
    """Export the JSON Schema of every bus message."""
    from schemas.export import SCHEMA_DIR, export

    written, removed = export(out or SCHEMA_DIR)
    for path in written:
        click.echo(f"wrote {path}")
    for path in removed:
        click.echo(f"removed {path} (no such message any more)")


@click.command()
@click.option(
    "--out",
    type=click.Path(path_type=Path, file_okay=False),
    default=None,
    help="Folder to write to (default: the package's schemas/vectors).",
)
def vectors(out: Path | None) -> None:
    """Write the protocol's test vectors: radio framing, random draws, the air's faults."""
    from deploy.experiments.vectors import FOLDER, write_vectors

    for path in write_vectors(out or FOLDER):
        click.echo(f"wrote {path}")


@click.command()
@click.option(
    "--out",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Write the file here instead of printing it.",
)
@game_options(default_iterations=100)
def settings(settings: GameSettings, out: Path | None) -> None:
    """Print a game's settings as JSON: the file `talkbots world --settings` reads. Takes the
    game flags of `run`; every field left out gets the default `run --help` shows."""
    document = settings.model_dump_json(indent=1) + "\n"
    if out is None:
        click.echo(document, nl=False)
    else:
        out.write_text(document, encoding="utf-8")
