"""The report's plots, one PNG per experiment family."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from deploy.experiments.report.common import Outcome, log_scale
from deploy.experiments.report.paper import (
    DROP_VALUES,
    RELEARNERS,
    SCALING_LEARNERS,
    Z_VALUES,
    present_sizes,
)


def _histograms(plt: Any, outcomes: dict[str, Outcome]) -> Any:
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, robots, paper in ((axes[0], 2, (5, 20)), (axes[1], 3, (10, 80))):
        for leader in ("pair", "bound"):
            values = outcomes[f"paper/{robots}/{leader}/wilson"].convergence
            values = values[values >= 0]
            ax.hist(values, bins=np.arange(0, 150, 4), alpha=0.55, label=f"IE, {leader}")
        ours = outcomes[f"paper/{robots}/pair/odometer"].convergence
        ax.hist(ours[ours >= 0], bins=np.arange(0, 150, 4), alpha=0.55, label="odometer, pair")
        ax.axvspan(*paper, color="grey", alpha=0.15, label=f"paper: {paper[0]}-{paper[1]}")
        if robots == 3:
            ax.axvline(27, color="black", linestyle="--", label="paper mean 27")
        ax.set(title=f"{robots} robots, 2 words", xlabel="convergence iteration", ylabel="seeds")
        ax.legend()
    return figure


def _vs_language_size(plt: Any, outcomes: dict[str, Outcome]) -> Any:
    sizes = present_sizes(outcomes)
    figure, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, robots in zip(axes, (2, 3), strict=True):
        for name, formula in SCALING_LEARNERS:
            medians = [
                outcomes[f"size/{robots}/{name}/{formula}/{size}"].stats["median"] for size in sizes
            ]
            label = name if name != "ie" else f"ie ({formula})"
            ax.plot(sizes, [np.nan if m is None else m for m in medians], "o-", label=label)
        floors = [outcomes[f"floor/{robots}/{size}"].stats["median"] for size in sizes]
        ax.plot(sizes, [np.nan if m is None else m for m in floors], "k--", label="floor")
        log_scale(
            ax,
            title=f"{robots} robots",
            xlabel="words = cues = actions",
            ylabel="median convergence iteration",
        )
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=8)
    return figure


def _relearning_vs_learning(plt: Any, outcomes: dict[str, Outcome]) -> Any:
    figure, axes = plt.subplots(
        1, len(RELEARNERS), figsize=(4.7 * len(RELEARNERS), 4), sharex=True, sharey=True
    )
    for ax, relearner in zip(axes, RELEARNERS, strict=True):
        for change in ("paper", "swap"):
            outcome = outcomes[f"change/{relearner}/{change}"]
            assert outcome.relearning is not None
            both = (outcome.convergence >= 0) & (outcome.relearning >= 0)
            ax.scatter(
                outcome.convergence[both],
                outcome.relearning[both],
                s=6,
                alpha=0.4,
                label=f"{change} change",
            )
        ax.plot([0, 150], [0, 150], "k-", lw=0.8, label="1x")
        ax.plot([0, 75], [0, 150], "k--", lw=0.8, label="2x")
        ax.set(
            title=relearner,
            xlabel="first learning (iterations)",
            ylabel="relearning (iterations)",
            xlim=(0, 150),
            ylim=(0, 300),
        )
        ax.legend(fontsize=8)
    return figure


def _sensitivity_to_z(plt: Any, outcomes: dict[str, Outcome]) -> Any:
    figure, ax = plt.subplots(figsize=(6, 4))
    for robots in (2, 3):
        for key, style in (("median", "o-"), ("mean", "s--")):
            ax.plot(
                Z_VALUES,
                [outcomes[f"z/{robots}/{z}"].stats[key] for z in Z_VALUES],
                style,
                label=f"{robots} robots, {key}",
            )
    ax.axvline(1.96, color="grey", lw=0.8)
    ax.set(xlabel="z", ylabel="convergence iteration", title="Sensitivity to z (IE, 2 words)")
    ax.legend()
    return figure


def _vs_radio_loss(plt: Any, outcomes: dict[str, Outcome]) -> Any:
    figure, ax = plt.subplots(figsize=(6, 4))
    for name, prefix in (("IE", "radio"), ("odometer", "radio/odometer")):
        for robots in (2, 3):
            medians = [outcomes[f"{prefix}/{robots}/{p}"].stats["median"] for p in DROP_VALUES]
            p95 = [outcomes[f"{prefix}/{robots}/{p}"].stats["p95"] for p in DROP_VALUES]
            ax.plot(DROP_VALUES, medians, "o-", label=f"{name}, {robots} robots, median")
            ax.plot(DROP_VALUES, p95, "s--", label=f"{name}, {robots} robots, p95")
    log_scale(
        ax,
        xlabel="radio packet drop probability",
        ylabel="convergence iteration",
        title="Convergence against radio loss (2 words)",
    )
    ax.legend()
    return figure


def _context_words(plt: Any, outcomes: dict[str, Outcome]) -> Any:
    figure, ax = plt.subplots(figsize=(6, 4))
    labels, converged = [], []
    for key, label in (("context", "with context"), ("no-context", "--no-context")):
        values = outcomes[f"scenario/context-words/{key}"].convergence
        labels.append(label)
        converged.append(100.0 * float(np.mean(values >= 0)))
    ax.bar(labels, converged, color=["tab:green", "tab:red"])
    ax.set(
        ylabel="seeds converged (%)", ylim=(0, 100), title="context-words: 4 behaviours, 2 words"
    )
    return figure


PLOTS = (
    ("convergence_histograms.png", _histograms),
    ("convergence_vs_language_size.png", _vs_language_size),
    ("relearning_vs_learning.png", _relearning_vs_learning),
    ("sensitivity_to_z.png", _sensitivity_to_z),
    ("convergence_vs_radio_loss.png", _vs_radio_loss),
    ("context_words.png", _context_words),
)


def write_plots(outcomes: dict[str, Outcome], out: Path) -> list[str]:
    """Every plot of the report, as PNG files in `out`; their names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for name, draw in PLOTS:
        figure = draw(plt, outcomes)
        figure.tight_layout()
        figure.savefig(out / name, dpi=110)
    plt.close("all")
    return [name for name, _ in PLOTS]
