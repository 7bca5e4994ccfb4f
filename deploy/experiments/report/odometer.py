"""The report's part on the fast learner: the odometer against IE and against the floor (an
idealised centralised searcher), how it relearns at every language size, what it holds while the
task stays put, and how it stands a lossy radio. docs/learners.md explains the learners."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from deploy.experiments.report.common import Experiment, Outcome, fmt, log_scale
from deploy.experiments.sweep import convergence_statistics
from schemas.learner_settings import LearnerSettings
from schemas.radio import RadioFaults, RadioSettings
from schemas.settings import GameSettings
from schemas.task import Task
from world.engines.floor import floor_convergence

ODOMETER = LearnerSettings(name="odometer")
CHANGE_POINTS = (200, 2000)
CHANGES = ("paper", "swap")
DROP = 0.1
#: Iterations after a change for the relearning, per word: room for the slowest seeds.
RELEARN_ITERATIONS_PER_WORD = 500
PLOT = "odometer.png"


def changed_task_of_size(words: int, change: str) -> Task:
    """Section 4.2's change on cue 1 (the leader now spins, the follower keeps its action), or
    cues 0 and 1 trading meanings; every other cue as it was (words = cues = actions)."""
    rows = [[cue, cue] for cue in range(words)]
    if change == "paper":
        rows[1] = [0, 1]
    else:
        rows[0], rows[1] = rows[1], rows[0]
    return Task(appropriate=tuple(tuple(row) for row in rows))


def odometer_experiments(
    seeds: int, sizes: Sequence[int], iterations_by_size: dict[int, int]
) -> list[Experiment]:
    found = []
    for size in sizes:
        for at in CHANGE_POINTS:
            for change in CHANGES:
                settings = GameSettings(
                    robots=2,
                    words=size,
                    iterations=at + RELEARN_ITERATIONS_PER_WORD * size,
                    task_change_at=at,
                    new_task=changed_task_of_size(size, change),
                    learner=ODOMETER,
                )
                found.append(Experiment(f"relearn/{change}/{at}/{size}", settings, seeds))
        radio = RadioSettings(default=RadioFaults(drop=DROP))
        for name in ("ie", "odometer"):
            settings = GameSettings(
                robots=2,
                words=size,
                iterations=iterations_by_size[size],
                radio=radio,
                learner=LearnerSettings(name=name),
            )
            found.append(Experiment(f"drop/{name}/{size}", settings, seeds))
    return found


def floor_outcomes(
    seeds: int, sizes: Sequence[int], iterations_by_size: dict[int, int]
) -> list[Outcome]:
    found = []
    for robots in (2, 3):
        for size in sizes:
            settings = GameSettings(robots=robots, words=size, iterations=iterations_by_size[size])
            started = time.perf_counter()
            convergence = floor_convergence(settings, np.arange(seeds, dtype=np.int64))
            outcome = Outcome(
                f"floor/{robots}/{size}",
                settings,
                convergence,
                None,
                time.perf_counter() - started,
            )
            outcome.stats = convergence_statistics(convergence)
            found.append(outcome)
    return found


def relearning_ratio(
    outcomes: dict[str, Outcome], change: str, at: int, size: int
) -> tuple[float | None, int]:
    """Per seed, relearning over the same seed's first learning without a change: the median,
    and the seeds that did not relearn."""
    again = outcomes[f"relearn/{change}/{at}/{size}"].relearning
    first = outcomes[f"size/2/odometer/wilson/{size}"].convergence
    assert again is not None
    both = (again > 0) & (first > 0)
    ratio = float(np.median(again[both] / first[both])) if both.any() else None
    return ratio, int(np.sum(again < 0))


def _ratio_cell(outcomes: dict[str, Outcome], change: str, at: int, size: int) -> str:
    ratio, missing = relearning_ratio(outcomes, change, at, size)
    return f"{fmt(ratio, 2)} ({missing})"


def _median(outcome: Outcome) -> float | None:
    median: float | None = outcome.stats["median"]
    return median


def _times(slow: float | None, fast: float | None) -> str:
    return fmt(None if slow is None or not fast else slow / fast, 1) + "x"


def odometer_section(outcomes: dict[str, Outcome], sizes: Sequence[int]) -> list[str]:
    largest = sizes[-1]
    lines = [
        "## The odometer: faster than IE, near the floor",
        "",
        "Ours (`--learner odometer`, docs/learners.md): the troupe searches each cue's joint "
        "actions as the digits of an odometer, without repeats and without talking; the leader "
        "tries actions no other cue holds first; after a change it recalls the pairs other cues "
        "succeeded with. The floor: one centralised planner that picks every robot's action, "
        "knows the task's shape (one right action per robot and cue, none shared between cues) "
        "but not the task (`world/engines/floor.py`).",
        "",
        f"{largest} words = cues = actions, pair leader, median convergence iteration "
        "(not converged in brackets):",
        "",
        "| robots | IE (Wilson) | odometer | IE / odometer | floor | odometer / floor |",
        "|---|---|---|---|---|---|",
    ]
    for robots in (2, 3):
        ie = outcomes[f"size/{robots}/ie/wilson/{largest}"]
        ours = outcomes[f"size/{robots}/odometer/wilson/{largest}"]
        floor = outcomes[f"floor/{robots}/{largest}"]
        lines.append(
            f"| {robots} | {fmt(_median(ie))} ({ie.stats['not_converged']}) | "
            f"{fmt(_median(ours))} ({ours.stats['not_converged']}) | "
            f"{_times(_median(ie), _median(ours))} | {fmt(_median(floor))} | "
            f"{_times(_median(ours), _median(floor))} |"
        )
    lines += [
        "",
        "**Relearning** (2 robots): per seed, the iterations from the change to convergence on "
        "the new task over the same seed's first learning without a change; the median (not "
        "relearned in brackets). `paper`: on cue 1 the leader now spins, the follower does what "
        "it did; `swap`: cues 0 and 1 trade meanings. At the larger sizes a change at 200 comes "
        "before the first task is learned.",
        "",
        "| words | first learning, median | "
        + " | ".join(f"{c} at {at}" for at in CHANGE_POINTS for c in CHANGES)
        + " |",
        "|---|---|" + "---|" * len(CHANGE_POINTS) * len(CHANGES),
    ]
    for size in sizes:
        first = _median(outcomes[f"size/2/odometer/wilson/{size}"])
        cells = [_ratio_cell(outcomes, c, at, size) for at in CHANGE_POINTS for c in CHANGES]
        lines.append(f"| {size} | {fmt(first)} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "**Holding** (2 robots, no change): seeds that failed again after they had converged "
        "(a spurious relearning), in the language-size runs above.",
        "",
        "| words | " + " | ".join(str(s) for s in sizes) + " |",
        "|---|" + "---|" * len(sizes),
    ]
    for name in ("ie", "odometer"):
        cells = []
        for size in sizes:
            outcome = outcomes[f"size/2/{name}/wilson/{size}"]
            relapsed = None if outcome.relapses is None else int(np.sum(outcome.relapses > 0))
            runs, iterations = len(outcome.convergence), outcome.settings.iterations
            cells.append(f"{fmt(relapsed)} of {runs} in {iterations:,}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"**A lossy radio** (2 robots, {DROP:.0%} of packets dropped): median convergence "
        "(not converged in brackets).",
        "",
        "| words | IE | odometer | IE / odometer |",
        "|---|---|---|---|",
    ]
    for size in sizes:
        ie, ours = outcomes[f"drop/ie/{size}"], outcomes[f"drop/odometer/{size}"]
        lines.append(
            f"| {size} | {fmt(_median(ie))} ({ie.stats['not_converged']}) | "
            f"{fmt(_median(ours))} ({ours.stats['not_converged']}) | "
            f"{_times(_median(ie), _median(ours))} |"
        )
    return [*lines, "", f"![odometer]({PLOT})", ""]


def write_odometer_plot(outcomes: dict[str, Outcome], out: Path, sizes: Sequence[int]) -> str:
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    for at in CHANGE_POINTS:
        for change in CHANGES:
            ratios = [relearning_ratio(outcomes, change, at, size)[0] for size in sizes]
            ratios = [np.nan if r is None else r for r in ratios]
            left.plot(sizes, ratios, "o-", label=f"{change} change at {at}")
    left.axhline(1.0, color="black", lw=0.8)
    left.set(
        xlabel="words = cues = actions",
        ylabel="relearning / first learning (median)",
        title="Odometer, 2 robots: relearning",
        ylim=(0, 1.5),
    )
    left.legend(fontsize=8)
    _drop_panel(right, outcomes, sizes)
    figure.tight_layout()
    figure.savefig(out / PLOT, dpi=110)
    plt.close(figure)
    return PLOT


def _drop_panel(ax: Any, outcomes: dict[str, Outcome], sizes: Sequence[int]) -> None:
    for name, style in (("ie", "o-"), ("odometer", "s-")):
        medians = [_median(outcomes[f"drop/{name}/{size}"]) for size in sizes]
        ax.plot(sizes, [np.nan if m is None else m for m in medians], style, label=name)
    floors = [_median(outcomes[f"floor/2/{size}"]) for size in sizes]
    ax.plot(sizes, [np.nan if m is None else m for m in floors], "k--", label="floor, no loss")
    log_scale(
        ax,
        title=f"2 robots, {DROP:.0%} packet drop",
        xlabel="words = cues = actions",
        ylabel="median convergence iteration",
    )
    ax.legend(fontsize=8)
