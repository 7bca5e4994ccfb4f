"""The report's compositional section: learning time and memory against verbs x modifiers,
holistic against compositional, and what each makes of combinations it never heard."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from deploy.experiments.report.common import Experiment, Outcome, fmt, log_scale
from schemas.learner_settings import LearnerName, LearnerSettings
from schemas.settings import GameSettings

STRUCTURES: tuple[LearnerName, ...] = ("holistic", "compositional")
#: verbs x modifiers, and iterations per run: about four times holistic's mean there, so
#: that most holistic seeds converge (the compositional ones converge far sooner).
GRID: tuple[tuple[int, int, int], ...] = (
    (2, 2, 2_000),
    (3, 2, 4_000),
    (3, 3, 8_000),
    (4, 3, 20_000),
    (4, 4, 45_000),
    (5, 5, 100_000),
    (6, 6, 150_000),
)
HELD_OUT = (3, 3, 3)  # verbs, modifiers, combinations held out
HELD_OUT_ITERATIONS = 8_000


def _settings(learner: LearnerName, verbs: int, modifiers: int, **fields: Any) -> GameSettings:
    return GameSettings(
        scenario="compositional",
        robots=2,
        leader="bound",
        verbs=verbs,
        modifiers=modifiers,
        learner=LearnerSettings(name=learner),
        **fields,
    )


def grid(max_words: int) -> list[tuple[int, int, int]]:
    """The grid points whose verbs and modifiers both fit the report's language-size limit."""
    return [point for point in GRID if max(point[:2]) <= max_words]


def compositional_experiments(seeds: int, *, max_words: int) -> list[Experiment]:

    found = []
    for learner in STRUCTURES:
        for verbs, modifiers, iterations in grid(max_words):
            settings = _settings(learner, verbs, modifiers, iterations=iterations)
            key = f"compositional/{learner}/{verbs}x{modifiers}"
            found.append(Experiment(key, settings, max(10, seeds // 2)))
        verbs, modifiers, held = HELD_OUT
        settings = _settings(
            learner, verbs, modifiers, held_out=held, iterations=HELD_OUT_ITERATIONS
        )
        found.append(Experiment(f"held-out/{learner}", settings, max(10, seeds // 2)))
    return found


def _memory(settings: GameSettings) -> tuple[int, int]:
    cells = settings.table_cells_by_robot()
    return cells["leader"], cells["f1"]


def write_compositional_plot(outcomes: dict[str, Outcome], out: Path, *, max_words: int) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = grid(max_words)
    labels = [f"{v}x{m}" for v, m, _ in points]
    figure, (time_ax, memory_ax) = plt.subplots(1, 2, figsize=(12, 4.5))
    for learner in STRUCTURES:
        found = [outcomes[f"compositional/{learner}/{v}x{m}"] for v, m, _ in points]
        medians = [o.stats["median"] for o in found]
        time_ax.plot(
            labels, [float("nan") if m is None else m for m in medians], "o-", label=learner
        )
        cells = [_memory(o.settings) for o in found]
        for side, style, role in ((0, "o-", "leader"), (1, "s--", "follower")):
            memory_ax.plot(labels, [c[side] for c in cells], style, label=f"{learner}, {role}")
    across = "verbs x modifiers"
    title = "Learning time (2 robots, bound leader, IE)"
    log_scale(time_ax, title=title, xlabel=across, ylabel="median convergence iteration")
    log_scale(memory_ax, title="Memory per robot", xlabel=across, ylabel="table cells (x16 bytes)")
    for ax in (time_ax, memory_ax):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    figure.tight_layout()
    name = "compositional_vs_holistic.png"
    figure.savefig(out / name, dpi=110)
    return name


def _cell(stats: dict[str, Any], iterations: int) -> str:

    if stats["median"] is None:
        return f"none of {stats['seeds']} in {iterations:,}"
    missing = f", {stats['not_converged']} not converged" if stats["not_converged"] else ""
    return f"{fmt(stats['median'])} ({fmt(stats['p5'])}-{fmt(stats['p95'])}){missing}"


def compositional_section(outcomes: dict[str, Outcome], *, max_words: int) -> list[str]:

    lines = [
        "## Compositional utterances: learning each concept once",
        "",
        "`--scenario compositional`: a cue is a verb (a motion) and a modifier (its speed); the "
        "leader says a two-word utterance, each word framed in its own half of the radio's "
        "4-bit values; every robot must make that motion at that speed. `holistic` learns a "
        "table row per whole utterance (the paper's baseline); `compositional` learns a verb "
        "table and a modifier table, both from the one task-based reinforcement. 2 robots, "
        "bound leader, IE (Wilson). Memory: table cells of the leader and of a follower (two "
        "float64 counters each), as `talkbots sweep --json` reports them.",
        "",
        "| verbs x modifiers | holistic median (p5-p95) | compositional median (p5-p95) | "
        "speed-up | holistic cells leader / follower | compositional cells leader / follower |",
        "|---|---|---|---|---|---|",
    ]
    for verbs, modifiers, iterations in grid(max_words):
        holistic = outcomes[f"compositional/holistic/{verbs}x{modifiers}"]
        composed = outcomes[f"compositional/compositional/{verbs}x{modifiers}"]
        h, c = holistic.stats, composed.stats
        ratio = (
            "" if h["median"] is None or not c["median"] else f"x{h['median'] / c['median']:.1f}"
        )

        hl, hf = _memory(holistic.settings)
        cl, cf = _memory(composed.settings)
        lines.append(
            f"| {verbs} x {modifiers} | {_cell(h, iterations)} | {_cell(c, iterations)} | "
            f"{ratio} | {hl} / {hf} | {cl} / {cf} |"
        )
    verbs, modifiers, held = HELD_OUT
    lines += [
        "",
        "![compositional](compositional_vs_holistic.png)",
        "",
        f"Held-out combinations ({verbs} x {modifiers}, {held} combinations never cued while "
        "learning, each verb and modifier still cued in others): the share the learned "
        "language solves afterwards, the leader composing an utterance it never said and the "
        "follower acting on one it never heard.",
        "",
        "| learner | held-out combinations solved (mean over seeds) | median convergence |",
        "|---|---|---|",
    ]
    for learner in STRUCTURES:
        outcome = outcomes[f"held-out/{learner}"]
        solved = outcome.held_out_success
        lines.append(
            f"| {learner} | {'' if solved is None else f'{solved:.0%}'} | "
            f"{fmt(outcome.stats['median'])} |"
        )
    return [*lines, ""]
