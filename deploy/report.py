"""`talkbots report`: the paper's experiments rerun from nothing, side by side with its figures."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from agents.learners import Formula
from deploy.report_compositional import (
    compositional_experiments,
    compositional_section,
    write_compositional_plot,
)
from deploy.sweep import convergence_statistics, sweep
from schemas.radio import RadioFaults, RadioSettings
from schemas.settings import GameSettings, LearnerName, LearnerSettings, ScenarioName, Task

RELEARNERS: tuple[LearnerName, ...] = ("ie", "ie-forget", "sweep")

LANGUAGE_SIZES = (2, 3, 4, 5, 6, 7, 8)
#: Iterations per run by language size: long enough for IE's median on 3 robots to fit.
ITERATIONS_BY_SIZE = {2: 1000, 3: 3000, 4: 6000, 5: 10000, 6: 16000, 7: 24000, 8: 32000}
SCALING_LEARNERS: tuple[tuple[LearnerName, Formula], ...] = (
    ("ie", "wilson"),
    ("ie", "printed"),
    ("ie-stay", "wilson"),
    ("ie-forget", "wilson"),
    ("ucb1", "wilson"),
    ("thompson", "wilson"),
    ("sweep", "wilson"),
)
Z_VALUES = (0.25, 0.5, 1.0, 1.5, 1.96, 2.5, 3.0, 4.0)
DROP_VALUES = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5)
CORRUPTION_VOCABULARIES = (2, 16, 40, 300)
#: Scenarios whose outcome depends on physics run on the scalar engine, one seed at a time.
SCENARIO_ITERATIONS: dict[ScenarioName, int] = {
    "paper": 1000,
    "bright-dark-warm": 1500,
    "context-words": 1500,
}
# Section 4.2's change: on the second cue the leader now spins while the follower goes straight.
PAPER_CHANGE = Task(appropriate=((0, 0), (0, 1)))
SWAPPED = Task(appropriate=((1, 1), (0, 0)))
CHANGE_AT = 200
#: The paper notes relearning depends on "how firmly the previous behavior is entrenched".
EARLY_CHANGE_AT = 50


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


def _run(experiment: Experiment) -> Outcome:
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
    return outcome


def experiments(seeds: int, *, max_words: int = LANGUAGE_SIZES[-1]) -> list[Experiment]:
    sizes = [size for size in LANGUAGE_SIZES if size <= max_words]
    found: list[Experiment] = []
    for robots in (2, 3):
        for leader in ("pair", "bound"):
            for formula in ("wilson", "printed"):
                settings = GameSettings(
                    robots=robots,
                    words=2,
                    leader=leader,
                    iterations=1000,
                    learner=LearnerSettings(formula=formula),
                )
                found.append(Experiment(f"paper/{robots}/{leader}/{formula}", settings, seeds * 5))
    for robots in (2, 3):
        for name, formula in SCALING_LEARNERS:
            for size in sizes:
                settings = GameSettings(
                    robots=robots,
                    words=size,
                    iterations=ITERATIONS_BY_SIZE[size],
                    learner=LearnerSettings(name=name, formula=formula),
                )
                found.append(Experiment(f"size/{robots}/{name}/{formula}/{size}", settings, seeds))
    for name in RELEARNERS:
        for change_name, task in (("paper", PAPER_CHANGE), ("swap", SWAPPED)):
            settings = GameSettings(
                robots=2,
                words=2,
                iterations=CHANGE_AT + 1000,
                task_change_at=CHANGE_AT,
                new_task=task,
                learner=LearnerSettings(name=name),
            )
            found.append(Experiment(f"change/{name}/{change_name}", settings, seeds * 5))
    early = GameSettings(
        robots=2,
        words=2,
        iterations=EARLY_CHANGE_AT + 1000,
        task_change_at=EARLY_CHANGE_AT,
        new_task=PAPER_CHANGE,
    )
    found.append(Experiment("change/ie/paper-early", early, seeds * 5))
    for robots in (2, 3):
        for z in Z_VALUES:
            settings = GameSettings(
                robots=robots, words=2, iterations=1000, learner=LearnerSettings(z=z)
            )
            found.append(Experiment(f"z/{robots}/{z}", settings, seeds * 5))
    scenario_seeds = max(3, seeds // 3)
    for scenario, iterations in SCENARIO_ITERATIONS.items():
        settings = GameSettings(scenario=scenario, robots=2, iterations=iterations)
        found.append(Experiment(f"scenario/{scenario}/context", settings, scenario_seeds))
    context_free = GameSettings(
        scenario="context-words",
        robots=2,
        iterations=SCENARIO_ITERATIONS["context-words"],
        context=False,
    )
    found.append(Experiment("scenario/context-words/no-context", context_free, scenario_seeds))
    for robots in (2, 3):
        for drop in DROP_VALUES:
            radio = RadioSettings(default=RadioFaults(drop=drop))
            settings = GameSettings(robots=robots, words=2, iterations=3000, radio=radio)
            found.append(Experiment(f"radio/{robots}/{drop}", settings, seeds * 5))
    return found + compositional_experiments(seeds, max_words=max_words)


def run_all(
    seeds: int,
    *,
    workers: int,
    max_words: int,
    on_done: Callable[[Outcome], None] | None = None,
) -> dict[str, Outcome]:
    planned = experiments(seeds, max_words=max_words)
    # Longest first, so the two workers finish together.
    planned.sort(key=lambda e: -e.settings.iterations * e.seeds * e.settings.robots)
    outcomes: dict[str, Outcome] = {}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for outcome in pool.map(_run, planned):
            outcomes[outcome.key] = outcome
            if on_done is not None:
                on_done(outcome)
    return outcomes


def _fmt(value: float | None, digits: int = 0) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def stats_row(label: str, stats: dict[str, Any]) -> str:
    return (
        f"| {label} | {_fmt(stats['mean'], 1)} | {_fmt(stats['median'])} | {_fmt(stats['p5'])} | "
        f"{_fmt(stats['p95'])} | {_fmt(stats['min'])} | {_fmt(stats['max'])} | "
        f"{stats['not_converged']} / {stats['seeds']} |"
    )


STATS_HEADER = (
    "| | mean | median | p5 | p95 | min | max | not converged |\n|---|---|---|---|---|---|---|---|"
)


def present_sizes(outcomes: dict[str, Outcome]) -> list[int]:
    return [size for size in LANGUAGE_SIZES if f"size/2/ie/wilson/{size}" in outcomes]


def write_plots(outcomes: dict[str, Outcome], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, robots, paper in ((axes[0], 2, (5, 20)), (axes[1], 3, (10, 80))):
        for leader in ("pair", "bound"):
            values = outcomes[f"paper/{robots}/{leader}/wilson"].convergence
            values = values[values >= 0]
            ax.hist(values, bins=np.arange(0, 150, 4), alpha=0.55, label=f"IE, {leader}")
        ax.axvspan(*paper, color="grey", alpha=0.15, label=f"paper: {paper[0]}-{paper[1]}")
        if robots == 3:
            ax.axvline(27, color="black", linestyle="--", label="paper mean 27")
        ax.set(title=f"{robots} robots, 2 words", xlabel="convergence iteration", ylabel="seeds")
        ax.legend()
    figure.tight_layout()
    figure.savefig(out / "convergence_histograms.png", dpi=110)
    written.append("convergence_histograms.png")

    sizes = present_sizes(outcomes)
    figure, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, robots in zip(axes, (2, 3), strict=True):
        for name, formula in SCALING_LEARNERS:
            medians = [
                outcomes[f"size/{robots}/{name}/{formula}/{size}"].stats["median"] for size in sizes
            ]
            label = name if name != "ie" else f"ie ({formula})"
            ax.plot(sizes, [np.nan if m is None else m for m in medians], "o-", label=label)
        ax.set(
            yscale="log",
            title=f"{robots} robots",
            xlabel="words = cues = actions",
            ylabel="median convergence iteration",
        )
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(out / "convergence_vs_language_size.png", dpi=110)
    written.append("convergence_vs_language_size.png")

    figure, axes = plt.subplots(1, 3, figsize=(14, 4), sharex=True, sharey=True)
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
    figure.tight_layout()
    figure.savefig(out / "relearning_vs_learning.png", dpi=110)
    written.append("relearning_vs_learning.png")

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
    figure.tight_layout()
    figure.savefig(out / "sensitivity_to_z.png", dpi=110)
    written.append("sensitivity_to_z.png")

    figure, ax = plt.subplots(figsize=(6, 4))
    for robots in (2, 3):
        medians = [outcomes[f"radio/{robots}/{p}"].stats["median"] for p in DROP_VALUES]
        p95 = [outcomes[f"radio/{robots}/{p}"].stats["p95"] for p in DROP_VALUES]
        ax.plot(DROP_VALUES, medians, "o-", label=f"{robots} robots, median")
        ax.plot(DROP_VALUES, p95, "s--", label=f"{robots} robots, p95")
    ax.set(
        xlabel="radio packet drop probability",
        ylabel="convergence iteration",
        yscale="log",
        title="Convergence against radio loss (IE, 2 words)",
    )
    ax.legend()
    figure.tight_layout()
    figure.savefig(out / "convergence_vs_radio_loss.png", dpi=110)
    written.append("convergence_vs_radio_loss.png")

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
    figure.tight_layout()
    figure.savefig(out / "context_words.png", dpi=110)
    written.append("context_words.png")
    plt.close("all")
    return written


def _median_ratio(outcome: Outcome) -> tuple[float | None, int, int]:
    assert outcome.relearning is not None
    both = (outcome.convergence >= 0) & (outcome.relearning >= 0)
    if not both.any():
        return None, 0, len(both)
    ratio = float(np.median(outcome.relearning[both] / np.maximum(outcome.convergence[both], 1)))
    return ratio, int(np.sum(outcome.relearning < 0)), len(both)


def _spread(stats: dict[str, Any]) -> str:
    return f"mean {_fmt(stats['mean'], 1)}, p5-p95 {_fmt(stats['p5'])}-{_fmt(stats['p95'])}"


def growth_per_word(outcomes: dict[str, Outcome], robots: int, name: str, formula: str) -> str:
    """The factor by which the median grows per added word, fitted on a log scale."""
    points = [
        (size, outcomes[f"size/{robots}/{name}/{formula}/{size}"].stats["median"])
        for size in present_sizes(outcomes)
    ]
    points = [(size, median) for size, median in points if median]
    if len(points) < 2:
        return "–"
    slope = np.polyfit([p[0] for p in points], np.log([p[1] for p in points]), 1)[0]
    return f"x{np.exp(slope):.2f} per word"


def side_by_side(outcomes: dict[str, Outcome]) -> list[str]:
    paper = {leader: outcomes[f"paper/2/{leader}/wilson"].stats for leader in ("pair", "bound")}
    three = {leader: outcomes[f"paper/3/{leader}/wilson"].stats for leader in ("pair", "bound")}
    ratios = {
        key: _median_ratio(outcomes[f"change/ie/{key}"])[0] for key in ("paper-early", "paper")
    }
    return [
        "## Side by side (IE, Wilson bound)",
        "",
        "| experiment | paper | talkbots, pair leader | talkbots, bound leader |",
        "|---|---|---|---|",
        f"| 2 robots, 2 words | 5 to 20 iterations | {_spread(paper['pair'])} | "
        f"{_spread(paper['bound'])} |",
        f"| 3 robots, 2 words | mean 27, range 10-80 | {_spread(three['pair'])} | "
        f"{_spread(three['bound'])} |",
        f"| growing the language, 2 robots | 'increases exponentially' | "
        f"{growth_per_word(outcomes, 2, 'ie', 'wilson')} | |",
        f"| changed task, relearning / learning | 1x to 2x | "
        f"{_fmt(ratios['paper-early'], 2)} (change at {EARLY_CHANGE_AT}), "
        f"{_fmt(ratios['paper'], 2)} (change at {CHANGE_AT}) | cannot: one action, one word |",
        "",
        "The bound leader (its word tied to its action, as in every row of Table 1) matches the "
        "paper's two- and three-robot figures; the pair leader, as the text describes it, has "
        "twice as many choices per cue and takes about twice as long. A bound leader cannot "
        "learn section 4.2's changed task at all: it would have to spin on both cues, so it "
        "says the same word on both. Relearning time grows with how long the old task was "
        "rewarded, as the paper warns: IE's counters make an old habit expensive to unlearn.",
        "",
    ]


def markdown(
    outcomes: dict[str, Outcome], plots: Sequence[str], seconds: float, *, max_words: int
) -> str:
    lines = [
        "# talkbots: the paper's experiments, rerun",
        "",
        f"Made by `talkbots report` in {seconds:.0f} s. Convergence as defined in the learning "
        "core: the first iteration after the last failure by which every cue has been seen. "
        "Statistics are over converged seeds; `not converged` counts the rest.",
        "",
        *side_by_side(outcomes),
        "## Two and three robots, two words (section 4.1)",
        "",
        "Paper: 2 robots converge in 5 to 20 iterations; 3 robots average 27 (range 10-80).",
        "",
        STATS_HEADER,
    ]
    for robots in (2, 3):
        for leader in ("pair", "bound"):
            for formula in ("wilson", "printed"):
                stats = outcomes[f"paper/{robots}/{leader}/{formula}"].stats
                lines.append(stats_row(f"{robots} robots, {leader}, {formula}", stats))
    lines += ["", "![histograms](convergence_histograms.png)", ""]
    sizes = present_sizes(outcomes)
    lines += [
        "## Language size (section 4.1: 'learning time increases exponentially')",
        "",
        "Words = cues = actions, pair mode, median convergence iteration "
        "(not-converged seeds in brackets).",
        "",
    ]
    for robots in (2, 3):
        lines += [f"**{robots} robots**", ""]
        lines.append("| learner | " + " | ".join(str(s) for s in sizes) + " |")
        lines.append("|---|" + "---|" * len(sizes))
        for name, formula in SCALING_LEARNERS:
            cells = []
            for size in sizes:
                stats = outcomes[f"size/{robots}/{name}/{formula}/{size}"].stats
                cells.append(f"{_fmt(stats['median'])} ({stats['not_converged']})")
            label = name if name != "ie" else f"ie ({formula})"
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["![scaling](convergence_vs_language_size.png)", ""]
    lines += [
        "## Changed task (section 4.2)",
        "",
        f"2 robots, 2 words, pair mode; the task changes after iteration {CHANGE_AT}. `paper`: "
        "on the second cue the leader now spins while the follower goes straight; `swap`: the "
        "two cues trade meanings; `paper-early`: the paper's change after iteration "
        f"{EARLY_CHANGE_AT}, before the habit is entrenched. Paper: relearning takes 1x to 2x "
        "the first learning time.",
        "",
        "| learner | change | first learning, median | relearning, median | median ratio "
        "| not relearned |",
        "|---|---|---|---|---|---|",
    ]
    changes = [(n, c) for n in RELEARNERS for c in ("paper", "swap")]
    for relearner, change in [("ie", "paper-early"), *changes]:
        outcome = outcomes[f"change/{relearner}/{change}"]
        assert outcome.relearning is not None
        again = convergence_statistics(outcome.relearning)
        ratio, missing, total = _median_ratio(outcome)
        lines.append(
            f"| {relearner} | {change} | {_fmt(outcome.stats['median'])} | "
            f"{_fmt(again['median'])} | {_fmt(ratio, 2)} | {missing} / {total} |"
        )
    lines += ["", "![relearning](relearning_vs_learning.png)", ""]
    lines += ["## Sensitivity to z", "", STATS_HEADER]
    for robots in (2, 3):
        for z in Z_VALUES:
            lines.append(stats_row(f"{robots} robots, z = {z}", outcomes[f"z/{robots}/{z}"].stats))
    lines += ["", "![z](sensitivity_to_z.png)", ""]
    lines += [
        "## Radio loss",
        "",
        "Each 4-bit packet is dropped independently with the given probability. A follower that "
        "hears nothing whole acts from its silence row; failures while the radio failed do not "
        "count against convergence (see `world/convergence.py`).",
        "",
        STATS_HEADER,
    ]
    for robots in (2, 3):
        for drop in DROP_VALUES:
            stats = outcomes[f"radio/{robots}/{drop}"].stats
            lines.append(stats_row(f"{robots} robots, drop {drop:.0%}", stats))
    lines += ["", "![radio](convergence_vs_radio_loss.png)", ""]
    lines += corruption_section()
    lines += scenario_section(outcomes)
    lines += compositional_section(outcomes, max_words=max_words)
    return "\n".join(lines) + "\n"


def scenario_section(outcomes: dict[str, Outcome]) -> list[str]:
    lines = [
        "## Scenarios: reward from the world, context-dependent words",
        "",
        "2 robots, IE. `bright-dark-warm`: the world's own state is the cue and reaching the "
        "next zone is the reward. `context-words`: 4 behaviours, 2 words; followers read the "
        "word by the light they stand in (`--no-context`: they cannot).",
        "",
        STATS_HEADER,
    ]
    for scenario in SCENARIO_ITERATIONS:
        lines.append(stats_row(scenario, outcomes[f"scenario/{scenario}/context"].stats))
    lines.append(
        stats_row("context-words --no-context", outcomes["scenario/context-words/no-context"].stats)
    )
    return [*lines, "", "![context](context_words.png)", ""]


def corruption_section(*, probability: float = 0.1, transmissions: int = 20_000) -> list[str]:
    """How often a corrupted bit turns into a wrong word, by vocabulary (the framing cannot
    prevent it; drops, duplicates and reordering never make one)."""
    from agents.radio import RadioLink, encode_word, packets_per_word
    from agents.randomness import DecisionSource

    lines = [
        f"### Wrong words from corrupted bits ({probability:.0%} of packets get one bit flipped, "
        f"{transmissions:,} transmissions each)",
        "",
        "| words | packets per word | bits on air | heard right | heard wrong | lost or garbled |",
        "|---|---|---|---|---|---|",
    ]
    for words in CORRUPTION_VOCABULARIES:
        link = RadioLink(RadioFaults(corrupt=probability), DecisionSource(0), 0, 1)
        right = wrong = 0
        for iteration in range(1, transmissions + 1):
            word = iteration % words
            heard = link.receive(encode_word(word, words=words), iteration=iteration, words=words)
            right += heard == word
            wrong += heard is not None and heard != word
        k = packets_per_word(words)
        lines.append(
            f"| {words} | {k} | {4 * k} | {right / transmissions:.2%} | "
            f"{wrong / transmissions:.2%} | {1 - (right + wrong) / transmissions:.2%} |"
        )
    return [*lines, ""]


def build_report(
    out: Path,
    *,
    seeds: int,
    workers: int,
    max_words: int = LANGUAGE_SIZES[-1],
    on_done: Callable[[Outcome], None] | None = None,
) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    outcomes = run_all(seeds, workers=workers, max_words=max_words, on_done=on_done)
    plots = [
        *write_plots(outcomes, out),
        write_compositional_plot(outcomes, out, max_words=max_words),
    ]
    seconds = time.perf_counter() - started
    document = markdown(outcomes, plots, seconds, max_words=max_words)
    (out / "report.md").write_text(document, encoding="utf-8")
    results = {
        key: {
            "settings": o.settings.model_dump(mode="json"),
            "convergence": o.stats,
            "relearning": None if o.relearning is None else convergence_statistics(o.relearning),
            "wall_seconds": o.seconds,
            **({} if o.held_out_success is None else {"held_out_success": o.held_out_success}),
            **(
                {"memory": o.settings.table_cells_by_robot()}
                if o.settings.scenario == "compositional"
                else {}
            ),
        }
        for key, o in sorted(outcomes.items())
    }
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    return out / "report.md"
