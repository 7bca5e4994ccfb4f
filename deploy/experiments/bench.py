"""`talkbots bench`: figures that compare, measured side by side in one run of the command."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, Field

from deploy import launch
from deploy.experiments.bare import bare_chain, bare_population
from schemas.base import CLOSED
from schemas.flags import Flag
from schemas.processes import DashboardChoice, Topology, TroupeOptions
from schemas.settings import GameSettings

#: The largest troupe whose full mesh of peers forms here in reasonable time (64 did not in 60 s).
MESH_FORMS_UP_TO = 32


class BenchOptions(BaseModel):
    """`talkbots bench`: what it measures, how often, and where it writes the figures."""

    model_config = CLOSED

    robot_counts: Annotated[
        tuple[Annotated[int, Field(ge=2)], ...],
        Flag("--robots", help="Troupe sizes (repeatable)."),
    ] = (2, 3, 8, 32, 64)
    iterations: Annotated[int, Field(ge=10), Flag(help="Iterations per run.")] = 500
    dashboard_repeats: Annotated[
        int, Field(ge=1), Flag(help="Runs with and without the dashboard (best taken).")
    ] = 3
    repeats: Annotated[
        int,
        Field(ge=1),
        Flag(help="Runs of each chain per troupe size (best taken, alternated)."),
    ] = 3
    populations: Annotated[
        tuple[Annotated[int, Field(ge=2)], ...],
        Flag("--population", help="Population sizes (repeatable), in --population-arenas."),
    ] = (32, 64)
    population_arenas: Annotated[int, Field(ge=1), Flag(help="Arenas of each population.")] = 4
    json_path: Annotated[Path | None, Flag("--json", help="Write every figure here.")] = None
    plot_path: Annotated[
        Path | None, Flag("--plot", help="Plot iterations/s against troupe size here.")
    ] = None


def distributed_rate(
    settings: GameSettings,
    *,
    dashboard: DashboardChoice,
    runs_dir: Path,
    topology: Topology = "peer",
    secure: Path | None = None,
) -> float:
    """Iterations per second of one distributed run, as its world measured it."""
    options = TroupeOptions(
        runs_dir=runs_dir,
        dashboard=dashboard,
        log_level="WARNING",
        topology=topology,
        secure=secure,
    )
    troupe, summary = launch.play_to_end(settings, options, who="bench")
    if launch.exit_code(troupe) != 0 or not summary.iterations_per_second:
        raise RuntimeError(f"benchmark run {troupe.run_id} failed: {summary.failure}")
    return float(summary.iterations_per_second)


def talkbots_chain(
    *, robots: int, iterations: int, runs_dir: Path, topology: Topology = "peer"
) -> dict[str, Any]:
    """One distributed talkbots run: rate, latency, start-up time and robots' peak RSS."""
    settings = GameSettings(robots=robots, words=2, iterations=iterations, seed=1)
    options = TroupeOptions(runs_dir=runs_dir, log_level="WARNING", topology=topology)
    troupe, summary = launch.play_to_end(settings, options, who="bench")
    latency, played, world_cpu = (
        summary.iteration_latency_ms,
        summary.iterations_run,
        summary.world_cpu_seconds,
    )
    if launch.exit_code(troupe) != 0 or not played or latency is None or world_cpu is None:
        raise RuntimeError(f"benchmark run {troupe.run_id} failed: {summary.failure}")
    counters = summary.robot_counters.values()
    rss = [c.get("peak_rss_kib", 0) for c in counters]
    robot_cpu = [c["cpu_ms_in_run"] / 1000 for c in counters if "cpu_ms_in_run" in c]
    return {
        "iterations_per_second": summary.iterations_per_second,
        "latency_p50_ms": latency["p50"],
        "latency_p99_ms": latency["p99"],
        "startup_seconds": summary.startup_seconds,
        "robot_peak_rss_mib_max": max(rss) / 1024 if rss else None,
        # CPU per iteration, all threads: where a 2-core machine's time goes.
        "world_cpu_us_per_iteration": 1e6 * world_cpu / played,
        "robot_cpu_us_per_iteration_mean": 1e6 * sum(robot_cpu) / len(robot_cpu) / played
        if robot_cpu
        else None,
    }


def population_rate(
    *, robots: int, arenas: int, rounds: int, runs_dir: Path, repeats: int = 1
) -> dict[str, Any]:
    """Game-iterations per second of a distributed population of pair games (a
    game-iteration: one speaker and one hearer acting), the best of `repeats` runs, each
    beside a run of the bare zenoh population (bus/bare_population.py) of the same size."""
    from deploy.launch.population import play_population_distributed
    from schemas.population import PopulationSettings

    settings = PopulationSettings(robots=robots, arenas=arenas, migration=0.01, rounds=rounds)
    options = TroupeOptions(runs_dir=runs_dir, log_level="WARNING")
    rates, bares = [], []
    for _ in range(repeats):
        bares.append(bare_population(robots=robots, arenas=arenas, rounds=rounds))
        played = play_population_distributed(settings, options)
        if played.summary is None or played.summary.outcome != "completed":
            raise RuntimeError(f"benchmark population {played.troupe.run_id} failed")
        rates.append(played.summary.game_iterations_per_second)
    bare = max(bares, key=lambda run: run["game_iterations_per_second"])
    return {
        "robots": robots,
        "arenas": arenas,
        "rounds": rounds,
        "runs": rates,
        "best": max(rates),
        "bare": bare,
        "bare_runs": [run["game_iterations_per_second"] for run in bares],
        "ratio": max(rates) / bare["game_iterations_per_second"],
    }


def engines(*, seeds: int, iterations: int) -> dict[str, float]:
    """Game-iterations per second: the batched engine against the scalar one (2 robots,
    2 words)."""
    import time

    import numpy as np

    from world.engines.batched import play_batched
    from world.engines.scalar import play

    settings = GameSettings(robots=2, words=2, iterations=iterations)
    started = time.perf_counter()
    play_batched(settings, np.arange(seeds))
    batched = seeds * iterations / (time.perf_counter() - started)
    scalar_seeds = max(1, seeds // 500)
    started = time.perf_counter()
    for seed in range(scalar_seeds):
        play(settings.model_copy(update={"seed": seed}))
    scalar = scalar_seeds * iterations / (time.perf_counter() - started)
    return {
        "batched_game_iterations_per_second": batched,
        "scalar_game_iterations_per_second": scalar,
        "ratio": batched / scalar,
    }


def cold_callbacks() -> dict[str, Any]:
    """A population robot's callbacks in one process, warm and with the caches cold
    (deploy/experiments/cold.py): what the same work costs hot and as a distributed robot
    finds it after every wake-up."""
    from deploy.experiments.cold import callback_costs

    return callback_costs()


#: The dashboard's cost is measured over runs at least this long: 500 iterations are over in
#: under a second, where the dashboard's first frames (its blueprint, the arena) weigh as
#: much as the rest of the run.
DASHBOARD_MIN_ITERATIONS = 3_000


def dashboard_cost(*, robots: int, iterations: int, repeats: int) -> dict[str, Any]:
    """The iteration rate with and without a dashboard saving to a file, alternated."""
    settings = GameSettings(robots=robots, words=2, iterations=iterations, seed=1)
    without, with_dashboard = [], []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            without.append(distributed_rate(settings, dashboard="none", runs_dir=Path(folder)))
            with_dashboard.append(
                distributed_rate(settings, dashboard="save", runs_dir=Path(folder))
            )
    best_without, best_with = max(without), max(with_dashboard)
    pairs = [ours / theirs for ours, theirs in zip(with_dashboard, without, strict=True)]
    return {
        "robots": robots,
        "iterations": iterations,
        "without_dashboard_iterations_per_second": best_without,
        "with_dashboard_iterations_per_second": best_with,
        "ratio": best_with / best_without,
        #: Each pair of runs (with, then without, back to back): the worst one counts.
        "pair_ratios": pairs,
        "worst_pair_ratio": min(pairs),
        "runs": {"without": without, "with": with_dashboard},
    }


def write(path: Path, figures: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")


def chains(
    *,
    robot_counts: list[int],
    iterations: int,
    runs_dir: Path,
    repeats: int = 1,
    other_too: bool = True,
) -> list[dict[str, Any]]:
    """Bare zenoh against talkbots, side by side for each troupe size, in the topology the
    default command line picks for it (peers, or a router for large troupes), the bare chain
    in the same one: the best of `repeats` runs of each, alternated, so that a busy moment of
    the machine spoils neither alone. other_too: the largest troupe of up to 32 robots once
    more in the other topology (peers where the default puts a router, and the other way)."""
    rows = []
    default = TroupeOptions()
    sizes: list[tuple[int, Topology]] = [
        (robots, "router" if default.through_router(robots) else "peer") for robots in robot_counts
    ]
    both = [size for size in sizes if size[0] <= MESH_FORMS_UP_TO]
    if other_too and both:
        robots, topology = max(both)
        sizes.append((robots, "peer" if topology == "router" else "router"))
    for robots, topology in sizes:
        bares, ours = [], []
        for _ in range(repeats):
            bares.append(
                bare_chain(
                    robots=robots, iterations=iterations, through_router=topology == "router"
                )
            )
            ours.append(
                talkbots_chain(
                    robots=robots, iterations=iterations, runs_dir=runs_dir, topology=topology
                )
            )
        bare = max(bares, key=lambda run: run["iterations_per_second"])
        best = dict(max(ours, key=lambda run: run["iterations_per_second"]))
        best["robot_peak_rss_mib_max"] = max(run["robot_peak_rss_mib_max"] or 0 for run in ours)
        # zenoh alone at talkbots' rate: a process woken less often costs more an iteration,
        # so the bare chain's CPU at its own rate is not what zenoh costs our robots.
        paced = bare_chain(
            robots=robots,
            iterations=iterations,
            through_router=topology == "router",
            pace_hz=best["iterations_per_second"],
        )
        rows.append(
            {
                "robots": robots,
                "topology": topology,
                "bare": bare,
                "bare_at_talkbots_rate": paced,
                "talkbots": best,
                "ratio": best["iterations_per_second"] / bare["iterations_per_second"],
                "runs": {
                    "bare": [run["iterations_per_second"] for run in bares],
                    "talkbots": [run["iterations_per_second"] for run in ours],
                },
            }
        )
    return rows


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    router = [row for row in rows if row.get("topology") == "router"]
    rows = [row for row in rows if row.get("topology", "peer") == "peer"]
    robots = [row["robots"] for row in rows]
    figure, ax = plt.subplots(figsize=(6, 4))
    ax.plot(
        robots, [r["bare"]["iterations_per_second"] for r in rows], "o-", label="bare zenoh chain"
    )
    ax.plot(
        robots,
        [r["talkbots"]["iterations_per_second"] for r in rows],
        "s-",
        label="talkbots (distributed)",
    )
    if router:
        ax.plot(
            [r["robots"] for r in router],
            [r["bare"]["iterations_per_second"] for r in router],
            "v",
            label="bare zenoh chain through a router",
        )
        ax.plot(
            [r["robots"] for r in router],
            [r["talkbots"]["iterations_per_second"] for r in router],
            "^",
            label="talkbots through a router",
        )
    ax.axhline(100, color="grey", lw=0.8, ls="--", label="target for 32 robots")
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="robots (processes)",
        ylabel="iterations/s",
        title="Distributed iteration rate on 2 cores",
    )
    sizes = sorted({row["robots"] for row in rows + router})
    ax.set_xticks(sizes, [str(r) for r in sizes])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
