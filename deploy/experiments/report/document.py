"""`talkbots report`: the report's text, and the whole report built from nothing."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from deploy.experiments.report.common import STATS_HEADER, Outcome, fmt, stats_row
from deploy.experiments.report.compositional import (
    compositional_section,
    write_compositional_plot,
)
from deploy.experiments.report.figures import write_plots
from deploy.experiments.report.odometer import odometer_section, write_odometer_plot
from deploy.experiments.report.paper import (
    CHANGE_AT,
    CORRUPTION_VOCABULARIES,
    DROP_VALUES,
    EARLY_CHANGE_AT,
    LANGUAGE_SIZES,
    RELEARNERS,
    SCALING_LEARNERS,
    SCENARIO_ITERATIONS,
    Z_VALUES,
    present_sizes,
    run_all,
)
from deploy.experiments.report.population import (
    population_section,
    run_population,
    write_population_plot,
)
from deploy.experiments.sweep import convergence_statistics
from schemas.radio import RadioFaults


def _median_ratio(outcome: Outcome) -> tuple[float | None, int, int]:
    assert outcome.relearning is not None
    both = (outcome.convergence >= 0) & (outcome.relearning >= 0)
    if not both.any():
        return None, 0, len(both)
    ratio = float(np.median(outcome.relearning[both] / np.maximum(outcome.convergence[both], 1)))
    return ratio, int(np.sum(outcome.relearning < 0)), len(both)


def _spread(stats: dict[str, Any]) -> str:
    return f"mean {fmt(stats['mean'], 1)}, p5-p95 {fmt(stats['p5'])}-{fmt(stats['p95'])}"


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
        f"{fmt(ratios['paper-early'], 2)} (change at {EARLY_CHANGE_AT}), "
        f"{fmt(ratios['paper'], 2)} (change at {CHANGE_AT}) | cannot: one action, one word |",
        "",
        "The bound leader (its word tied to its action, as in every row of Table 1) matches the "
        "paper's two- and three-robot figures; the pair leader, as the text describes it, has "
        "twice as many choices per cue and takes about twice as long. A bound leader cannot "
        "learn section 4.2's changed task at all: it would have to spin on both cues, so it "
        "says the same word on both. Relearning time grows with how long the old task was "
        "rewarded, as the paper warns: IE's counters make an old habit expensive to unlearn.",
        "",
    ]


def size_section(outcomes: dict[str, Outcome]) -> list[str]:
    """Section 4.1's growing language: medians by language size and learner."""
    lines: list[str] = []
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
                cells.append(f"{fmt(stats['median'])} ({stats['not_converged']})")
            label = name if name != "ie" else f"ie ({formula})"
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        floors = [outcomes[f"floor/{robots}/{size}"].stats for size in sizes]
        cells = [f"{fmt(stats['median'])} ({stats['not_converged']})" for stats in floors]
        lines.append("| *floor: a centralised planner* | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["![scaling](convergence_vs_language_size.png)", ""]
    return lines


def change_section(outcomes: dict[str, Outcome]) -> list[str]:
    """Section 4.2's changed task: relearning against first learning."""
    lines = [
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
            f"| {relearner} | {change} | {fmt(outcome.stats['median'])} | "
            f"{fmt(again['median'])} | {fmt(ratio, 2)} | {missing} / {total} |"
        )
    lines += ["", "![relearning](relearning_vs_learning.png)", ""]
    return lines


def z_and_radio_sections(outcomes: dict[str, Outcome]) -> list[str]:
    """Sensitivity to z, and convergence against radio loss."""
    lines = ["## Sensitivity to z", "", STATS_HEADER]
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
    for name in ("ie", "odometer"):
        for robots in (2, 3):
            for drop in DROP_VALUES:
                key = (
                    f"radio/{robots}/{drop}" if name == "ie" else f"radio/odometer/{robots}/{drop}"
                )
                stats = outcomes[key].stats
                lines.append(stats_row(f"{name}, {robots} robots, drop {drop:.0%}", stats))
    lines += ["", "![radio](convergence_vs_radio_loss.png)", ""]
    return lines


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
        stats = outcomes[f"paper/{robots}/pair/odometer"].stats
        lines.append(stats_row(f"{robots} robots, pair, odometer (ours)", stats))
    lines += ["", "![histograms](convergence_histograms.png)", ""]
    lines += size_section(outcomes)
    lines += odometer_section(outcomes, present_sizes(outcomes))
    lines += change_section(outcomes)
    lines += z_and_radio_sections(outcomes)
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
    populations = run_population(seeds)
    plots = [
        *write_plots(outcomes, out),
        write_compositional_plot(outcomes, out, max_words=max_words),
        write_odometer_plot(outcomes, out, present_sizes(outcomes)),
        write_population_plot(populations, out),
    ]
    seconds = time.perf_counter() - started
    document = markdown(outcomes, plots, seconds, max_words=max_words)
    document += "\n".join(population_section(populations)) + "\n"
    (out / "report.md").write_text(document, encoding="utf-8")
    results = {
        key: {
            "settings": o.settings.model_dump(mode="json"),
            "convergence": o.stats,
            "relearning": None if o.relearning is None else convergence_statistics(o.relearning),
            "wall_seconds": o.seconds,
            **({} if o.relapses is None else {"seeds_that_relapsed": int(np.sum(o.relapses > 0))}),
            **({} if o.held_out_success is None else {"held_out_success": o.held_out_success}),
            **(
                {"memory": o.settings.table_cells_by_robot()}
                if o.settings.scenario == "compositional"
                else {}
            ),
        }
        for key, o in sorted(outcomes.items())
    }
    results["population"] = {
        "games_to_convergence": {
            learner: {str(n): games.tolist() for n, games in by_size.items()}
            for learner, by_size in populations.games.items()
        },
        "dialects": {str(m): found for m, found in populations.dialects.items()},
        "wall_seconds": populations.seconds,
    }
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    return out / "report.md"
