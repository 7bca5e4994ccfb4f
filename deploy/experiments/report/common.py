"""What the report's parts share: an experiment (settings over seeds), its outcome, and how
a row of statistics is written."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from deploy.experiments.sweep import convergence_statistics, sweep
from schemas.settings import GameSettings


@dataclass(frozen=True)
class Experiment:
    key: str
    settings: GameSettings
    seeds: int


@dataclass
class Outcome:
    key: str
    settings: GameSettings
    convergence: npt.NDArray[np.int64]
    relearning: npt.NDArray[np.int64] | None
    seconds: float
    stats: dict[str, Any] = field(default_factory=dict)
    #: Mean share of held-out combinations solved (compositional scenario with held_out).
    held_out_success: float | None = None
    #: Per seed, failures after it first converged (batched runs without a task change).
    relapses: npt.NDArray[np.int64] | None = None


def run_one(experiment: Experiment) -> Outcome:
    result = sweep(experiment.settings, experiment.seeds)
    outcome = Outcome(
        experiment.key,
        experiment.settings,
        result.convergence,
        result.relearning,
        result.wall_seconds,
    )
    outcome.stats = convergence_statistics(result.convergence)
    if result.generalisation:
        outcome.held_out_success = float(np.mean(result.generalisation))
    outcome.relapses = result.relapses
    return outcome


def fmt(value: float | None, digits: int = 0) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def stats_row(label: str, stats: dict[str, Any]) -> str:
    return (
        f"| {label} | {fmt(stats['mean'], 1)} | {fmt(stats['median'])} | {fmt(stats['p5'])} | "
        f"{fmt(stats['p95'])} | {fmt(stats['min'])} | {fmt(stats['max'])} | "
        f"{stats['not_converged']} / {stats['seeds']} |"
    )


STATS_HEADER = (
    "| | mean | median | p5 | p95 | min | max | not converged |\n|---|---|---|---|---|---|---|---|"
)


def log_scale(ax: Any, **labels: str) -> None:
    """Label a plot's axes, its y axis on a log scale (learning times span decades)."""
    ax.set(yscale="log", **labels)
