"""`talkbots conformance`: run a robot of someone else's in a troupe and judge it by the
protocol's rules (deploy/experiments/conformance.py)."""

from __future__ import annotations

from pathlib import Path

import click

from deploy.cli.game_flags import game_options
from schemas.processes import TroupeOptions
from schemas.settings import GameSettings


@click.command(context_settings={"allow_interspersed_args": False})
@click.option(
    "--role",
    type=click.Choice(["follower", "leader"]),
    default="follower",
    show_default=True,
    help="The role the outside robot plays (a follower plays the last follower's id).",
)
@click.option(
    "--runs-dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=Path("runs"),
    show_default=True,
)
@game_options(default_iterations=60, default_seed=7)
@click.argument("command", nargs=-1, required=True)
def conformance(
    settings: GameSettings, role: str, runs_dir: Path, command: tuple[str, ...]
) -> None:
    """Start a world and talkbots' other robots, run the outside robot from COMMAND (after
    `--`; `{run}`, `{id}`, `{endpoint}` and `{leader}` in it are replaced), then print one
    line per rule and `N passed, M failed`; exit 0 only if every rule passed."""
    from deploy.experiments.conformance import play_with_outside_robot, verdicts
    from deploy.launch.local import new_run_id

    options = TroupeOptions(
        runs_dir=runs_dir,
        run_id=f"conformance-{new_run_id(settings.seed)}",
        dashboard="none",
        topology="peer",
    )
    run_dir, robot_id, code = play_with_outside_robot(settings, options, role, command)
    click.echo(f"run {run_dir.name}: the outside robot played {robot_id} (logs in {run_dir})")
    found = verdicts(run_dir, robot_id, code)
    for verdict in found:
        click.echo(verdict.line())
    failed = sum(not v.passed for v in found)
    click.echo(f"{len(found) - failed} passed, {failed} failed")
    raise SystemExit(1 if failed else 0)
