"""The experiment commands: `sweep`, `report`, `bench`, `bench-hosts` and `soak`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from deploy.cli.game_flags import game_options
from deploy.cli.offline import report_audit
from deploy.cli.output import over_seeds, print_convergence, wide_console, write_json
from deploy.experiments.bench import BenchOptions
from deploy.experiments.soak import SoakOptions
from schemas.command_line import FlagError, from_flags, model_options
from schemas.processes import Topology
from schemas.settings import GameSettings


@click.command()
@click.option("--seeds", type=click.IntRange(min=1), default=1000, show_default=True)
@click.option("--json", "json_path", type=click.Path(path_type=Path), default=None)
@click.option(
    "--population",
    type=int,
    default=None,
    help="Sweep a population of this many robots instead (--iterations: its rounds).",
)
@click.option("--arenas", type=int, default=None, help="With --population: arenas A.")
@click.option("--game-size", type=int, default=None, help="With --population: robots a game K.")
@click.option("--migration", type=float, default=None, help="With --population: chance P.")
@game_options(default_iterations=2000)
def sweep(settings: GameSettings, seeds: int, json_path: Path | None, **population: Any) -> None:
    """Convergence over seeds S..S+N-1 (S: --seed) on the batched engine."""
    from deploy.cli.population import sweep_population
    from deploy.experiments.sweep import sweep as run_sweep

    if population["population"] is not None:
        sweep_population(settings, seeds, json_path, **population)
        return
    if any(value is not None for value in population.values()):
        raise FlagError("sweep: --arenas, --game-size and --migration go with --population")
    result = over_seeds(seeds, lambda done: run_sweep(settings, seeds, on_progress=done))
    document = result.as_json()
    out = wide_console()
    out.print(
        f"{settings.robots} robots, {settings.n_words} words, leader {settings.leader}, "
        f"learner {settings.learner.name} ({settings.learner.formula}, z={settings.learner.z}), "
        f"{seeds} seeds x {settings.iterations} iterations"
    )
    print_convergence(out, document["convergence"], seeds, "convergence")
    if "relearning" in document and document["relearning"]["mean"] is not None:
        again = document["relearning"]
        out.print(
            f"relearning: mean {again['mean']:.1f}, median {again['median']:.0f}, "
            f"not relearned {again['not_converged']}"
        )
    if "seeds_that_relapsed" in document:
        out.print(
            f"relapsed (failed again after converging): {document['seeds_that_relapsed']} seeds"
        )
    out.print(
        f"{result.game_iterations_per_second:,.0f} game-iterations/s ({result.wall_seconds:.2f} s)"
    )
    if json_path is not None:
        write_json(json_path, document)


@click.command()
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

    from deploy.experiments.report import build_report, experiments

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


@click.command()
@model_options(BenchOptions)
def bench(**flags: Any) -> None:
    """Side by side in one run: bare zenoh chain against talkbots, engines, memory, start-up,
    and the dashboard's cost."""
    import tempfile

    from deploy.experiments import bench as measure

    options = from_flags(BenchOptions, flags)
    iterations, repeats = options.iterations, options.repeats
    with tempfile.TemporaryDirectory() as folder:
        rows = measure.chains(
            robot_counts=list(options.robot_counts),
            iterations=iterations,
            runs_dir=Path(folder),
            repeats=repeats,
        )
        # Once for the whole bench (each population played `repeats` times beside its bare
        # twin), not once for each troupe size.
        populations = [
            measure.population_rate(
                robots=robots,
                arenas=options.population_arenas,
                rounds=iterations,
                runs_dir=Path(folder),
                repeats=repeats,
            )
            for robots in options.populations
        ]
    click.echo(
        f"best of {repeats}: robots | bare it/s | talkbots it/s | ratio | talkbots p50 / p99 ms "
        "| start-up s | robot peak RSS MiB | CPU us/iteration world, robot (bare: world, robot)"
    )
    for row in rows:
        ours, bare = row["talkbots"], row["bare"]
        robot_cpu = ours["robot_cpu_us_per_iteration_mean"] or 0.0
        bare_robot_cpu = bare.get("robot_cpu_us_per_iteration_mean") or 0.0
        size = f"{row['robots']} {row['topology']}"
        click.echo(
            f"{size:>10} | {bare['iterations_per_second']:9,.0f} | "
            f"{ours['iterations_per_second']:13,.0f} | {row['ratio']:5.2f} | "
            f"{ours['latency_p50_ms']:6.2f} / {ours['latency_p99_ms']:6.2f} | "
            f"{ours['startup_seconds']:10.2f} | {ours['robot_peak_rss_mib_max']:.1f} | "
            f"{ours['world_cpu_us_per_iteration']:,.0f}, {robot_cpu:,.0f} "
            f"({bare['world_cpu_us_per_iteration']:,.0f}, {bare_robot_cpu:,.0f})"
        )
        paced = row["bare_at_talkbots_rate"]
        click.echo(
            f"{'':>10}   bare zenoh held to talkbots' rate: "
            f"{paced['iterations_per_second']:,.0f} it/s, CPU us/iteration world, robot "
            f"{paced['world_cpu_us_per_iteration']:,.0f}, "
            f"{paced.get('robot_cpu_us_per_iteration_mean') or 0.0:,.0f}"
        )
    for row in populations:
        click.echo(
            f"population of {row['robots']} in {row['arenas']} arenas, pair games: "
            f"{row['best']:,.0f} game-iterations/s (runs "
            f"{', '.join(f'{r:,.0f}' for r in row['runs'])}); bare zenoh population "
            f"{row['bare']['game_iterations_per_second']:,.0f} (runs "
            f"{', '.join(f'{r:,.0f}' for r in row['bare_runs'])}), ratio {row['ratio']:.2f}"
        )
    engines = measure.engines(seeds=10_000, iterations=200)
    click.echo(
        f"engines: batched {engines['batched_game_iterations_per_second']:,.0f} "
        f"game-iterations/s, scalar {engines['scalar_game_iterations_per_second']:,.0f} "
        f"(x{engines['ratio']:.0f})"
    )
    callbacks = measure.cold_callbacks()
    click.echo(
        f"a population robot's callbacks in one process ({callbacks['games']} games "
        f"replayed): {callbacks['warm_us_per_game']:,.0f} us a game warm, "
        f"{callbacks['cold_us_per_game']:,.0f} with the caches cold ({callbacks['flush_mib']} "
        f"MiB written before each message), x{callbacks['cold_over_warm']:.1f}"
    )
    dashboard_repeats = options.dashboard_repeats
    played = max(iterations, measure.DASHBOARD_MIN_ITERATIONS)
    cost = measure.dashboard_cost(robots=3, iterations=played, repeats=dashboard_repeats)
    click.echo(
        f"dashboard (3 robots, {played:,} iterations, best of {dashboard_repeats}): "
        f"{cost['without_dashboard_iterations_per_second']:,.0f} iterations/s without, "
        f"{cost['with_dashboard_iterations_per_second']:,.0f} with, ratio {cost['ratio']:.2f}; "
        f"pairs {', '.join(f'{r:.2f}' for r in cost['pair_ratios'])} "
        f"(worst {cost['worst_pair_ratio']:.2f})"
    )
    figures = {
        "chains": rows,
        "populations": populations,
        "engines": engines,
        "callbacks": callbacks,
        "dashboard": cost,
    }
    if options.json_path is not None:
        measure.write(options.json_path, figures)
    if options.plot_path is not None:
        measure.plot(rows, options.plot_path)


@click.command("bench-hosts")
@click.option("--iterations", type=click.IntRange(min=10), default=500, show_default=True)
@click.option("--repeats", type=click.IntRange(min=1), default=2, show_default=True)
@click.option("--loss", type=click.IntRange(0, 99), default=0, help="% loss on the robots' link.")
def bench_hosts(iterations: int, repeats: int, loss: int) -> None:
    """Iteration rate of 3 robots on one machine against three network namespaces (a router
    host, a world host, a robots host), plainly and securely. Needs root."""
    import subprocess
    import tempfile

    from deploy.experiments.bench import distributed_rate
    from deploy.rigs.netns import NamespacesUnavailable, hub_and_leaves, launch_over_namespaces
    from deploy.rigs.secure import init_credentials

    game = GameSettings(robots=3, words=2, seed=11, iterations=iterations)
    rates: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        credentials = root / "credentials"
        init_credentials(credentials, robots=3, router_hosts=("10.77.1.1", "10.77.2.1"))
        for repeat in range(repeats):
            setups: list[tuple[str, Topology, Path | None]] = [
                ("one machine, peers", "peer", None),
                ("one machine, router", "router", None),
                ("one machine, secure", "router", credentials),
            ]
            for name, topology, secure in setups:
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
                    raise FlagError(f"bench-hosts: {error}") from error
                label = name + (f", {loss}% loss" if loss else "")
                rates.setdefault(label, []).append(float(summary["iterations_per_second"]))
    click.echo(f"3 robots, {iterations} iterations, {repeats} runs each: iterations/s")
    for name, values in rates.items():
        click.echo(f"  {name:36} " + ", ".join(f"{v:,.0f}" for v in values))


@click.command("soak")
@model_options(SoakOptions)
@game_options(default_iterations=10_000_000)
def soak_command(settings: GameSettings, **flags: Any) -> None:
    """A long run with faults on a schedule (robot kills; radio bursts from --radio-burst),
    then the offline audit of its logs (as `talkbots check`). Exit 1 on a finding."""
    from deploy.experiments.soak import soak
    from deploy.rigs.partition import PartitionUnavailable

    try:
        result = soak(settings, from_flags(SoakOptions, flags))
    except PartitionUnavailable as error:
        raise FlagError(f"--partition-every: {error}") from error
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
