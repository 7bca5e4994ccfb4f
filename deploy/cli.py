"""`talkbots`: the command line."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from deploy.settings_cli import game_options, pass_settings
from schemas.settings import GameSettings

if TYPE_CHECKING:
    # Robot processes start through this module: rich is imported only where it is used.
    from rich.console import Console

log = logging.getLogger("talkbots")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--log-level",
    default="WARNING",
    show_default=True,
    type=click.Choice(["DEBUG", "INFO", "WARNING", "ERROR"], case_sensitive=False),
)
def main(log_level: str) -> None:
    """A troupe of robots that invents its own language (Yanco & Stein)."""
    logging.basicConfig(
        level=log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s %(message)s",
        stream=sys.stderr,
    )


def wide_console() -> Console:
    """A console at least as wide as the trace table, so a piped run does not fold its rows."""
    from rich.console import Console

    return Console(width=max(Console().width, 120))


def write_json(path: Path, document: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


def in_process_document(settings: GameSettings) -> tuple[dict[str, Any], Any]:
    from world.engine import lexicon, play, tables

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


@main.command()
@click.option("--in-process", is_flag=True, help="Run the whole troupe in this process.")
@click.option("--seed", type=click.IntRange(min=0), default=7, show_default=True)
@click.option(
    "--json",
    "json_path",
    type=click.Path(path_type=Path),
    default=None,
    help="Write settings, records, convergence, lexicon and tables here.",
)
@click.option(
    "--runs-dir", type=click.Path(path_type=Path), default=Path("runs"), show_default=True
)
@click.option("--run-id", default=None, help="Name of the run (default: time, seed, random).")
@click.option(
    "--pace",
    "pace_hz",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Cap the iteration rate (Hz), so a person can watch.",
)
@click.option(
    "--action-timeout",
    type=click.FloatRange(min=0.01),
    default=10.0,
    show_default=True,
    help="Seconds the world waits for each robot's action.",
)
@click.option(
    "--dashboard",
    type=click.Choice(["save", "spawn", "web", "none"]),
    default="none",
    show_default=True,
    help="save: runs/<id>/run.rrd; spawn: the native viewer; web: a web viewer URL.",
)
@click.option("--dashboard-url", default=None, help="Send the dashboard to a running viewer.")
@click.option(
    "--topology",
    type=click.Choice(["peer", "router"]),
    default="peer",
    show_default=True,
    help="peer: robots mesh with the world; router: all clients of a router child.",
)
@click.option(
    "--secure",
    type=click.Path(path_type=Path, exists=True, file_okay=False),
    default=None,
    metavar="DIR",
    help="Mutual TLS and access control from DIR (talkbots secure init); implies a router.",
)
@click.option(
    "--restart",
    "restart_policy",
    type=click.Choice(["on-failure", "never"]),
    default="on-failure",
    show_default=True,
    help="A robot that dies mid-run: restart it (it takes up its checkpoint), or end the run.",
)
@game_options(default_iterations=100)
@pass_settings
@click.pass_context
def run(
    context: click.Context,
    settings: GameSettings,
    in_process: bool,
    seed: int,
    json_path: Path | None,
    runs_dir: Path,
    run_id: str | None,
    pace_hz: float | None,
    action_timeout: float,
    dashboard: str,
    dashboard_url: str | None,
    topology: str,
    secure: Path | None,
    restart_policy: str,
) -> None:
    """Run one experiment and print it as the paper's Table 1, then the learned lexicon.

    Without --in-process: the world and one process per robot, over zenoh on this machine.
    """
    from deploy.trace import print_run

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
    from deploy.commands import run_distributed

    context.exit(
        run_distributed(
            settings,
            json_path=json_path,
            runs_dir=runs_dir,
            run_id=run_id,
            pace_hz=pace_hz,
            action_timeout=action_timeout,
            dashboard="url" if dashboard_url else dashboard,
            dashboard_url=dashboard_url,
            topology=topology,
            secure=secure,
            restart_policy=restart_policy,
        )
    )


@main.group()
def secure() -> None:
    """Credentials for a secure troupe: mutual TLS and the router's access control."""


@secure.command("init")
@click.argument("directory", type=click.Path(path_type=Path, file_okay=False))
@click.option("--robots", type=click.IntRange(2, 1024), default=3, show_default=True)
@click.option(
    "--router-host",
    "router_hosts",
    multiple=True,
    metavar="HOST",
    help="A name or address clients reach the router at (repeatable; localhost and "
    "127.0.0.1 always).",
)
def secure_init(directory: Path, robots: int, router_hosts: tuple[str, ...]) -> None:
    """Make a CA, a certificate per process (common name = its id) and an access control
    config in which only the world publishes world keys and each robot only its own."""
    from deploy.secure import init_credentials
    from deploy.settings_cli import SettingsError

    try:
        ids = init_credentials(directory, robots=robots, router_hosts=router_hosts)
    except (ValueError, OSError) as error:
        raise SettingsError(str(error)) from error
    click.echo(f"wrote a CA and certificates for {', '.join(ids)} to {directory}")
    click.echo("keys are readable by their owner only; give each host only its own .key")


@main.command()
@click.option("--seeds", type=click.IntRange(min=1), default=1000, show_default=True)
@click.option("--json", "json_path", type=click.Path(path_type=Path), default=None)
@game_options(default_iterations=2000)
@pass_settings
def sweep(settings: GameSettings, seeds: int, json_path: Path | None) -> None:
    """Convergence over seeds 0..N-1 on the batched engine."""
    from rich.console import Console
    from rich.progress import Progress

    from deploy.sweep import sweep as run_sweep

    console = Console(stderr=True)
    with Progress(console=console, transient=True) as progress:
        bar = progress.add_task("seeds", total=seeds)
        result = run_sweep(
            settings, seeds, on_progress=lambda done: progress.update(bar, completed=done)
        )
    document = result.as_json()
    stats = document["convergence"]
    out = wide_console()
    out.print(
        f"{settings.robots} robots, {settings.n_words} words, leader {settings.leader}, "
        f"learner {settings.learner.name} ({settings.learner.formula}, z={settings.learner.z}), "
        f"{seeds} seeds x {settings.iterations} iterations"
    )
    if stats["mean"] is None:
        out.print(f"no seed converged ({stats['not_converged']} of {seeds})")
    else:
        out.print(
            f"convergence: mean {stats['mean']:.1f}, median {stats['median']:.0f}, "
            f"p5 {stats['p5']:.0f}, p95 {stats['p95']:.0f}, min {stats['min']}, "
            f"max {stats['max']}, not converged {stats['not_converged']}"
        )
    if "relearning" in document and document["relearning"]["mean"] is not None:
        again = document["relearning"]
        out.print(
            f"relearning: mean {again['mean']:.1f}, median {again['median']:.0f}, "
            f"not relearned {again['not_converged']}"
        )
    out.print(
        f"{result.game_iterations_per_second:,.0f} game-iterations/s ({result.wall_seconds:.2f} s)"
    )
    if json_path is not None:
        write_json(json_path, document)


@main.command()
@click.option("--out", type=click.Path(path_type=Path), default=Path("report"), show_default=True)
@click.option(
    "--seeds",
    type=click.IntRange(min=10),
    default=100,
    show_default=True,
    help="Seeds per language-size point (5x for the two-word experiments).",
)
@click.option("--max-words", type=click.IntRange(2, 8), default=8, show_default=True)
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True)
def report(out: Path, seeds: int, max_words: int, workers: int) -> None:
    """Run the paper's experiments and write report.md with its plots."""
    from rich.console import Console
    from rich.progress import Progress

    from deploy.report import build_report, experiments

    console = Console(stderr=True)
    with Progress(console=console, transient=True) as progress:
        bar = progress.add_task("experiments", total=len(experiments(seeds, max_words=max_words)))
        path = build_report(
            out,
            seeds=seeds,
            workers=workers,
            max_words=max_words,
            on_done=lambda _: progress.advance(bar),
        )
    click.echo(f"wrote {path}")


@main.command()
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=None,
    help="Folder to write to (default: the package's schemas/json).",
)
def schemas(out: Path | None) -> None:
    """Export the JSON Schema of every bus message."""
    from schemas.export import SCHEMA_DIR, export

    for path in export(out or SCHEMA_DIR):
        click.echo(f"wrote {path}")


@main.command()
@click.option(
    "--robots",
    "robot_counts",
    type=click.IntRange(min=2),
    multiple=True,
    default=(2, 3, 8, 32),
    show_default=True,
    help="Troupe sizes (repeatable).",
)
@click.option("--iterations", type=click.IntRange(min=10), default=500, show_default=True)
@click.option("--dashboard-repeats", type=click.IntRange(min=1), default=3, show_default=True)
@click.option(
    "--repeats",
    type=click.IntRange(min=1),
    default=3,
    show_default=True,
    help="Runs of each chain per troupe size (best taken, alternated).",
)
@click.option("--json", "json_path", type=click.Path(path_type=Path), default=None)
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None)
def bench(
    robot_counts: tuple[int, ...],
    iterations: int,
    dashboard_repeats: int,
    repeats: int,
    json_path: Path | None,
    plot_path: Path | None,
) -> None:
    """Side by side in one run: bare zenoh chain against talkbots, engines, memory, start-up,
    and the dashboard's cost."""
    import tempfile

    from deploy import bench as measure

    with tempfile.TemporaryDirectory() as folder:
        rows = measure.chains(
            robot_counts=list(robot_counts),
            iterations=iterations,
            runs_dir=Path(folder),
            repeats=repeats,
        )
    click.echo(
        f"best of {repeats}: robots | bare it/s | talkbots it/s | ratio | talkbots p50 / p99 ms "
        "| start-up s | robot peak RSS MiB | CPU us/iteration world, robot"
    )
    for row in rows:
        ours, bare = row["talkbots"], row["bare"]
        robot_cpu = ours["robot_cpu_us_per_iteration_mean"] or 0.0
        size = f"{row['robots']}" + (" router" if row["topology"] == "router" else "")
        click.echo(
            f"{size:>9} | {bare['iterations_per_second']:9,.0f} | "
            f"{ours['iterations_per_second']:13,.0f} | {row['ratio']:5.2f} | "
            f"{ours['latency_p50_ms']:6.2f} / {ours['latency_p99_ms']:6.2f} | "
            f"{ours['startup_seconds']:10.2f} | {ours['robot_peak_rss_mib_max']:.1f} | "
            f"{ours['world_cpu_us_per_iteration']:,.0f}, {robot_cpu:,.0f}"
        )
    engines = measure.engines(seeds=10_000, iterations=200)
    click.echo(
        f"engines: batched {engines['batched_game_iterations_per_second']:,.0f} "
        f"game-iterations/s, scalar {engines['scalar_game_iterations_per_second']:,.0f} "
        f"(x{engines['ratio']:.0f})"
    )
    cost = measure.dashboard_cost(robots=3, iterations=iterations, repeats=dashboard_repeats)
    click.echo(
        f"dashboard (3 robots, best of {dashboard_repeats}): "
        f"{cost['without_dashboard_iterations_per_second']:,.0f} iterations/s without, "
        f"{cost['with_dashboard_iterations_per_second']:,.0f} with, ratio {cost['ratio']:.2f}"
    )
    figures = {"chains": rows, "engines": engines, "dashboard": cost}
    if json_path is not None:
        measure.write(json_path, figures)
    if plot_path is not None:
        measure.plot(rows, plot_path)


@main.command("bench-hosts")
@click.option("--iterations", type=click.IntRange(min=10), default=500, show_default=True)
@click.option("--repeats", type=click.IntRange(min=1), default=2, show_default=True)
@click.option("--loss", type=click.IntRange(0, 99), default=0, help="% loss on the robots' link.")
def bench_hosts(iterations: int, repeats: int, loss: int) -> None:
    """Iteration rate of 3 robots on one machine against three network namespaces (a router
    host, a world host, a robots host), plainly and securely. Needs root."""
    import subprocess
    import tempfile

    from deploy.bench import distributed_rate
    from deploy.netns import NamespacesUnavailable, hub_and_leaves, launch_over_namespaces
    from deploy.secure import init_credentials
    from deploy.settings_cli import SettingsError

    game = GameSettings(robots=3, words=2, seed=11, iterations=iterations)
    rates: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        credentials = root / "credentials"
        init_credentials(credentials, robots=3, router_hosts=("10.77.1.1", "10.77.2.1"))
        for repeat in range(repeats):
            for name, topology, secure in (
                ("one machine, peers", "peer", None),
                ("one machine, router", "router", None),
                ("one machine, secure", "router", credentials),
            ):
                troupe_runs = root / f"{repeat}-{topology}-{secure is not None}"
                rates.setdefault(name, []).append(
                    distributed_rate(
                        game,
                        dashboard="none",
                        runs_dir=troupe_runs,
                        topology=topology,
                        secure=secure,
                    )
                )
            for name, secure in (
                ("three namespaces", None),
                ("three namespaces, secure", credentials),
            ):
                folder = root / f"{repeat}-{name}"
                folder.mkdir()
                try:
                    with hub_and_leaves("stage", "troupe") as network:
                        if loss:
                            network.drop("troupe", loss)
                        summary = launch_over_namespaces(folder, network, game, secure=secure)
                except (NamespacesUnavailable, RuntimeError, subprocess.SubprocessError) as error:
                    raise SettingsError(f"bench-hosts: {error}") from error
                label = name + (f", {loss}% loss" if loss else "")
                rates.setdefault(label, []).append(float(summary["iterations_per_second"]))
    click.echo(f"3 robots, {iterations} iterations, {repeats} runs each: iterations/s")
    for name, values in rates.items():
        click.echo(f"  {name:36} " + ", ".join(f"{v:,.0f}" for v in values))


@main.command()
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False, exists=True))
def lexicon(run_dir: Path) -> None:
    """Print a run's learned language (runs/<id>) as tables, with its language metrics."""
    from deploy.language_metrics import all_metrics
    from deploy.settings_cli import SettingsError
    from deploy.trace import lexicon_sentences, lexicon_tables

    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        lines = (run_dir / "log.jsonl").read_text(encoding="utf-8").splitlines()
        records = [json.loads(line) for line in lines]
    except (OSError, json.JSONDecodeError) as error:
        raise SettingsError(f"{run_dir}: not a finished run ({error})") from error
    if summary.get("lexicon") is None:
        raise SettingsError(f"{run_dir}: the run has no learned lexicon (it did not finish)")
    console = wide_console()
    for title, table in lexicon_tables(summary["lexicon"]):
        console.print(title)
        console.print(table)
    for robot_id, rows in summary["lexicon"]["followers"].items():
        for sentence in lexicon_sentences(rows):
            console.print(f"{robot_id}: {sentence}")
    converged = summary.get("convergence_iteration")
    window = [r for r in records if converged is None or r["iteration"] > converged] or records
    settings = GameSettings.model_validate_json(json.dumps(summary["settings"]))
    # Compositional meanings are (verb, manner) and messages (verb word, modifier word).
    meanings = [settings.utterance_words(r["cue"]) for r in window]
    messages = [settings.utterance_words(r["word"]) for r in window]
    metrics = {"communicative_success": sum(r["reinforcement"] for r in window) / len(window)}
    metrics.update(all_metrics(meanings, messages))
    span = "after convergence" if converged is not None and window is not records else "all"
    if "held_out_success" in summary["lexicon"]:
        metrics["held_out_success"] = summary["lexicon"]["held_out_success"]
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


@main.command()
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False, exists=True))
def check(run_dir: Path) -> None:
    """Audit a finished run (runs/<id>): every iteration once, reinforcement as the task says,
    table counts equal to updates, radio packets and words accounted for. Exit 1 on a finding."""
    from deploy.check import audit_run
    from deploy.settings_cli import SettingsError

    try:
        audit = audit_run(run_dir)
    except (ValueError, KeyError) as error:
        raise SettingsError(f"{run_dir}: cannot audit it ({error})") from error
    report_audit(run_dir, audit)


@main.command("soak")
@click.option("--seconds", type=click.FloatRange(min=1), default=60.0, show_default=True)
@click.option(
    "--kill-every",
    type=click.FloatRange(min=0.5),
    default=10.0,
    show_default=True,
    help="Kill one robot (in turn) with SIGKILL this often; the supervisor restarts it.",
)
@click.option(
    "--runs-dir", type=click.Path(path_type=Path), default=Path("runs"), show_default=True
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--kill-world", is_flag=True, help="Kill the world too, in turn with the robots.")
@click.option(
    "--partition-every",
    type=click.FloatRange(min=0),
    default=0.0,
    help="Cut the world off from the robots this often (root: an nftables rule on its port).",
)
@click.option(
    "--partition-secs",
    type=click.FloatRange(min=1, max=25),
    default=12.0,
    show_default=True,
    help="How long each partition lasts (longer than the 10 s lease: both sides see it).",
)
@game_options(default_iterations=10_000_000)
@pass_settings
def soak_command(
    settings: GameSettings,
    seconds: float,
    kill_every: float,
    runs_dir: Path,
    seed: int,
    kill_world: bool,
    partition_every: float,
    partition_secs: float,
) -> None:
    """A long run with faults on a schedule (robot kills; radio bursts from --radio-burst),
    then the offline audit of its logs (as `talkbots check`). Exit 1 on a finding."""
    from deploy.partition import PartitionUnavailable
    from deploy.settings_cli import SettingsError
    from deploy.soak import soak

    try:
        result = soak(
            settings,
            seconds=seconds,
            kill_every=kill_every,
            runs_dir=runs_dir,
            kill_world=kill_world,
            partition_every=partition_every,
            partition_secs=partition_secs,
        )
    except PartitionUnavailable as error:
        raise SettingsError(f"--partition-every: {error}") from error
    for (at, name, pid, _), restarted, back in zip(
        result.kills, result.restarts, result.recoveries, strict=False
    ):
        recovered = "never acted again" if back is None else f"acting again after {back:.2f} s"
        click.echo(
            f"{at:7.1f} s  killed {name} (pid {pid}); restarted in {restarted:.2f} s, {recovered}"
        )
    for at, lasted, back in result.partitions:
        resumed = "never resumed" if back is None else f"the troupe played again {back:.2f} s after"
        click.echo(f"{at:7.1f} s  partitioned the world for {lasted:.1f} s; healed, {resumed}")
    report_audit(result.run_dir, result.audit)


@main.command()
def scenarios() -> None:
    """List the scenarios, a line each."""
    from schemas.settings import SCENARIOS

    for name, shape in SCENARIOS.items():
        click.echo(f"{name:17} {shape.summary}")


@main.command()
def learners() -> None:
    """List the learners, a line each."""
    from agents.learners import RULES

    for name, rule in RULES.items():
        click.echo(f"{name:13} {rule.summary}")
    click.echo(f"{'holistic':13} compositional scenario: ie, a table row per whole utterance")
    click.echo(
        f"{'compositional':13} compositional scenario: ie, a verb table and a modifier table"
    )


def _register_process_commands() -> None:
    from deploy.commands import dashboard, launch, robot, router, world

    main.add_command(launch)
    main.add_command(router)
    main.add_command(robot)
    main.add_command(world)
    main.add_command(dashboard)


_register_process_commands()

if __name__ == "__main__":
    main()
