"""The report's experiments: the paper's, rerun from nothing, and the first round's extensions."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from agents.learners import Formula
from deploy.experiments.report.common import Experiment, Outcome, run_one
from deploy.experiments.report.compositional import compositional_experiments
from deploy.experiments.report.odometer import floor_outcomes, odometer_experiments
from schemas.learner_settings import LearnerName, LearnerSettings
from schemas.radio import RadioFaults, RadioSettings
from schemas.scenarios import ScenarioName
from schemas.settings import GameSettings
from schemas.task import Task

RELEARNERS: tuple[LearnerName, ...] = ("ie", "ie-forget", "sweep", "odometer")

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
    ("odometer", "wilson"),
)
#: The odometer's two-robot runs are this long at least: long enough to show it holds what it
#: learned (0 relapses in 20,000 iterations without a change).
HOLD_ITERATIONS = 20_000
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


def changed_task(task: Task, *, at: int, learner: LearnerName = "ie") -> GameSettings:
    """Section 4.2's experiment: 2 robots, 2 words, the task changed after iteration `at`."""
    return GameSettings(
        robots=2,
        words=2,
        iterations=at + 1000,
        task_change_at=at,
        new_task=task,
        learner=LearnerSettings(name=learner),
    )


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
        odometer = GameSettings(robots=robots, words=2, learner=LearnerSettings(name="odometer"))
        found.append(Experiment(f"paper/{robots}/pair/odometer", odometer, seeds * 5))
    for robots in (2, 3):
        for name, formula in SCALING_LEARNERS:
            for size in sizes:
                iterations = ITERATIONS_BY_SIZE[size]
                if name == "odometer" and robots == 2:
                    iterations = max(iterations, HOLD_ITERATIONS)
                settings = GameSettings(
                    robots=robots,
                    words=size,
                    iterations=iterations,
                    learner=LearnerSettings(name=name, formula=formula),
                )
                found.append(Experiment(f"size/{robots}/{name}/{formula}/{size}", settings, seeds))
    for name in RELEARNERS:
        for change_name, task in (("paper", PAPER_CHANGE), ("swap", SWAPPED)):
            settings = changed_task(task, at=CHANGE_AT, learner=name)
            found.append(Experiment(f"change/{name}/{change_name}", settings, seeds * 5))
    early = changed_task(PAPER_CHANGE, at=EARLY_CHANGE_AT)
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
            odometer = settings.model_copy(update={"learner": LearnerSettings(name="odometer")})
            found.append(Experiment(f"radio/odometer/{robots}/{drop}", odometer, seeds * 5))
    found += odometer_experiments(seeds, sizes, ITERATIONS_BY_SIZE)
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
        for outcome in pool.map(run_one, planned):
            outcomes[outcome.key] = outcome
            if on_done is not None:
                on_done(outcome)
    sizes = [size for size in LANGUAGE_SIZES if size <= max_words]
    for outcome in floor_outcomes(seeds, sizes, ITERATIONS_BY_SIZE):
        outcomes[outcome.key] = outcome
        if on_done is not None:
            on_done(outcome)
    return outcomes


def present_sizes(outcomes: dict[str, Outcome]) -> list[int]:
    return [size for size in LANGUAGE_SIZES if f"size/2/ie/wilson/{size}" in outcomes]
