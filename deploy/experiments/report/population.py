"""The report's part on populations (docs/populations.md): how long N robots take to share a
language, against N beside the naming game's N^1.5; and how many languages A arenas keep
against the chance of migrating, with the time a migrant needs to be understood."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from deploy.experiments.population_sweep import convergence_rounds
from deploy.experiments.report.common import fmt
from schemas.learner_settings import LearnerName, LearnerSettings
from schemas.population import PopulationSettings
from world.engines.batched_population import play_population_batched

SIZES = (4, 8, 16, 32, 64, 128, 256)
#: IE, and the best of our learners in a population (the odometer, built for a fixed partner,
#: settles 11 of 100 populations of 4 and none of 16 in 1,500 rounds).
SCALING_LEARNERS: tuple[LearnerName, ...] = ("ie", "ie-stay")
SCALING_ROUNDS = 1000
NAMING_GAME_EXPONENT = 1.5
MIGRATIONS = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1)
DIALECT_ROBOTS, DIALECT_ARENAS, DIALECT_CUES, DIALECT_WORDS = 32, 4, 4, 8
DIALECT_ROUNDS = 3000
#: Migrants are timed from here: by then each arena has a language of its own.
MIGRANTS_FROM = 1500
DIALECT_LEARNER: LearnerName = "ie-stay"
BOOTSTRAP = 1000
PLOT = "population.png"


@dataclass
class PopulationOutcomes:
    #: learner -> size -> games until all-pairs success stays 1, per seed (-1: never).
    games: dict[str, dict[int, npt.NDArray[np.int64]]] = field(default_factory=dict)
    #: migration -> figures of the dialect experiment.
    dialects: dict[float, dict[str, Any]] = field(default_factory=dict)
    seconds: float = 0.0


def fitted_exponent(
    by_size: dict[int, npt.NDArray[np.int64]], *, resamples: int = BOOTSTRAP
) -> tuple[float, float, float] | None:
    """The slope of log(median games) against log(N), and its 95% bootstrap interval
    (seeds resampled within each N); None with fewer than two sizes where seeds converged."""
    sizes = [n for n, games in by_size.items() if np.any(games >= 0)]
    if len(sizes) < 2:
        return None
    converged = [by_size[n][by_size[n] >= 0] for n in sizes]
    x = np.log(sizes)
    slope = float(np.polyfit(x, np.log([np.median(g) for g in converged]), 1)[0])
    if not resamples:
        return slope, slope, slope
    generator = np.random.default_rng(0)
    slopes = []
    for _ in range(resamples):
        medians = [np.median(generator.choice(g, size=len(g))) for g in converged]
        slopes.append(np.polyfit(x, np.log(medians), 1)[0])
    low, high = np.percentile(slopes, [2.5, 97.5])
    return slope, float(low), float(high)


def run_population(seeds: int) -> PopulationOutcomes:
    started = time.perf_counter()
    outcomes = PopulationOutcomes()
    chosen = np.arange(seeds, dtype=np.int64)
    for learner in SCALING_LEARNERS:
        for n in SIZES:
            settings = PopulationSettings(
                robots=n, rounds=SCALING_ROUNDS, words=2, learner=LearnerSettings(name=learner)
            )
            at = convergence_rounds(play_population_batched(settings, chosen).success)
            outcomes.games.setdefault(learner, {})[n] = np.where(at >= 0, at * (n // 2), -1)
    dialect_seeds = chosen[: max(5, seeds // 4)]
    for migration in MIGRATIONS:
        settings = PopulationSettings(
            robots=DIALECT_ROBOTS,
            arenas=DIALECT_ARENAS,
            cues=DIALECT_CUES,
            words=DIALECT_WORDS,
            migration=migration,
            rounds=DIALECT_ROUNDS,
            learner=LearnerSettings(name=DIALECT_LEARNER),
        )
        played = play_population_batched(settings, dialect_seeds, migrants_from=MIGRANTS_FROM)
        waits = np.array(played.migrant_rounds)
        outcomes.dialects[migration] = {
            "languages": played.languages.tolist(),
            "dialects": played.dialects.tolist(),
            "success": played.success[-1].tolist(),
            "migrants_timed": len(waits),
            "migrant_rounds_median": float(np.median(waits)) if len(waits) else None,
            "migrant_rounds_p90": float(np.percentile(waits, 90)) if len(waits) else None,
            "migrants_censored": played.migrants_censored,
        }
    outcomes.seconds = time.perf_counter() - started
    return outcomes


def population_section(outcomes: PopulationOutcomes, plot: str | None = PLOT) -> list[str]:
    lines = [
        "## Populations",
        "",
        "N robots, each with one speaker and one hearer table for life, play games of 2 each "
        "round (docs/populations.md), on the batched population engine. Convergence: games "
        "played until all-pairs communicative success reaches 1 and stays there (one arena, 2 "
        f"cues, 2 words, {SCALING_ROUNDS} rounds).",
        "",
        "| robots | "
        + " | ".join(f"{name}: median games (not converged)" for name in SCALING_LEARNERS)
        + " |",
        "|---|" + "---|" * len(SCALING_LEARNERS),
    ]
    for n in SIZES:
        cells = []
        for learner in SCALING_LEARNERS:
            games = outcomes.games[learner][n]
            ok = games[games >= 0]
            cells.append(f"{fmt(float(np.median(ok)) if len(ok) else None)} ({np.sum(games < 0)})")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines.append("")
    for learner in SCALING_LEARNERS:
        fit = fitted_exponent(outcomes.games[learner])
        if fit is not None:
            lines.append(
                f"- {learner}: games grow as N^{fit[0]:.2f} (95% bootstrap interval "
                f"{fit[1]:.2f}-{fit[2]:.2f}); the naming game's: N^{NAMING_GAME_EXPONENT}."
            )
    lines += [
        "",
        f"Dialects: {DIALECT_ROBOTS} robots in {DIALECT_ARENAS} arenas, {DIALECT_CUES} cues, "
        f"{DIALECT_WORDS} words, {DIALECT_LEARNER}, {DIALECT_ROUNDS} rounds. A language: a class "
        "of mutually intelligible robots (each understands the other on every cue, classes "
        "joined through shared members); a dialect: robots speaking the same cue -> word map "
        "(with more words than cues, synonyms split one language into many dialects). A "
        f"migrant's wait: rounds from its arrival (from round {MIGRANTS_FROM} on) until every "
        "robot of its new arena understands it.",
        "",
        "| migration | languages: median (range) | dialects: median | all-pairs success: median "
        "| migrant's wait: median, p90 (timed, censored) |",
        "|---|---|---|---|---|",
    ]
    for migration, found in outcomes.dialects.items():
        languages = np.array(found["languages"])
        lines.append(
            f"| {migration} | {np.median(languages):.0f} ({languages.min()}-{languages.max()}) | "
            f"{np.median(found['dialects']):.0f} | {np.median(found['success']):.3f} | "
            f"{fmt(found['migrant_rounds_median'])}, {fmt(found['migrant_rounds_p90'])} "
            f"({found['migrants_timed']}, {found['migrants_censored']}) |"
        )
    if plot is not None:
        lines += ["", f"![populations]({plot})"]
    return [*lines, ""]


def write_population_plot(outcomes: PopulationOutcomes, out: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    for learner in SCALING_LEARNERS:
        sizes = [n for n in SIZES if np.any(outcomes.games[learner][n] >= 0)]
        medians = [
            np.median(outcomes.games[learner][n][outcomes.games[learner][n] >= 0]) for n in sizes
        ]
        fit = fitted_exponent(outcomes.games[learner], resamples=0)
        label = learner if fit is None else f"{learner} (N^{fit[0]:.2f})"
        left.plot(sizes, medians, marker="o", label=label)
    reference = np.array(SIZES, dtype=float)
    first = np.median(outcomes.games[SCALING_LEARNERS[0]][SIZES[0]])
    left.plot(
        reference,
        first * (reference / SIZES[0]) ** NAMING_GAME_EXPONENT,
        "k--",
        label="N^1.5 (naming game)",
    )
    left.set(
        xscale="log",
        yscale="log",
        xlabel="robots N",
        ylabel="games to convergence",
        title="one arena, games of 2, 2 cues, 2 words",
    )
    left.legend()
    migrations = list(outcomes.dialects)
    positions = range(len(migrations))
    for key, label in (("languages", "languages"), ("dialects", "dialects (cue -> word maps)")):
        right.plot(
            positions,
            [np.median(outcomes.dialects[m][key]) for m in migrations],
            marker="o",
            label=label,
        )
    right.set_xticks(list(positions), [str(m) for m in migrations])
    right.set(
        xlabel="migration P",
        ylabel="median at the end",
        title=f"{DIALECT_ARENAS} arenas, {DIALECT_ROBOTS} robots, {DIALECT_CUES} cues, "
        f"{DIALECT_WORDS} words",
    )
    right.legend()
    figure.tight_layout()
    figure.savefig(out / PLOT, dpi=110)
    plt.close(figure)
    return PLOT
