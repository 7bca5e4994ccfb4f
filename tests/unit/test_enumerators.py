"""The odometer: what it learns, how fast in iterations (not seconds), and what it holds."""

import numpy as np
import pytest

from agents.brains import radio_hold
from schemas.learner_settings import LearnerSettings
from schemas.radio import RadioFaults, RadioSettings
from schemas.settings import GameSettings
from schemas.task import Task
from world.convergence import batched_relapses
from world.engines.batched import play_batched

ODOMETER = LearnerSettings(name="odometer")
SEEDS = np.arange(100)


def identity(words: int, robots: int = 2) -> list[list[int]]:
    return [[cue] * robots for cue in range(words)]


def changed(words: int, change: str) -> Task:
    """Section 4.2's change on cue 1 (the leader now spins, the follower still does its own
    action), or cues 0 and 1 trading meanings; the other cues as they were."""
    rows = identity(words)
    if change == "paper":
        rows[1] = [0, 1]
    else:
        rows[0], rows[1] = rows[1], rows[0]
    return Task(appropriate=tuple(tuple(r) for r in rows))


def test_eight_words_are_learned_on_every_seed_in_a_few_hundred_iterations():
    settings = GameSettings(robots=2, words=8, iterations=1000, learner=ODOMETER)
    convergence = play_batched(settings, SEEDS).convergence
    assert (convergence > 0).all()
    # IE's median here is about 5,000 (docs/report/report.md); the joint space is 64 pairs
    # a cue, so no seed needs more than a pass over it.
    assert np.median(convergence) < 500 and convergence.max() < 1000


@pytest.mark.parametrize("change", ["paper", "swap"])
@pytest.mark.parametrize(("words", "at"), [(4, 200), (4, 2000), (8, 200)])
def test_a_changed_task_is_relearned_no_slower_than_it_was_learned(change, words, at):
    """At 8 words the change at 200 comes before most seeds have learned the first task."""
    learning = GameSettings(robots=2, words=words, iterations=at + 400 * words, learner=ODOMETER)
    first = play_batched(learning, SEEDS).convergence
    relearning = learning.model_copy(
        update={"task_change_at": at, "new_task": changed(words, change)}
    )
    again = play_batched(relearning, SEEDS).relearning
    assert again is not None and (again > 0).all()
    assert np.median(again / first) <= 1.0


def test_a_learned_language_is_held_while_the_task_stays_put():
    settings = GameSettings(robots=3, words=3, iterations=5000, learner=ODOMETER)
    result = play_batched(settings, SEEDS)
    assert (result.convergence > 0).all()
    assert result.relapses is not None and not result.relapses.any()


def test_relapses_count_the_failures_after_the_first_convergence():
    # Cues 0 and 1; converged at iteration 3 (both seen since the failure at 1), then a
    # failure at 5: one relapse. The second seed never converges.
    reinforcements = np.array([[0, 0], [1, 1], [1, 1], [1, 1], [0, 1], [1, 1]], dtype=bool)
    cues = np.array([[0, 0], [0, 0], [1, 0], [0, 0], [1, 0], [0, 0]])
    assert batched_relapses(reinforcements, cues, n_cues=2).tolist() == [1, 0]


def test_a_faulty_radio_makes_a_held_choice_harder_to_leave():
    perfect = GameSettings(robots=2, words=8)
    assert radio_hold(perfect) == 1
    lossy = RadioSettings(default=RadioFaults(drop=0.1))
    two = radio_hold(perfect.model_copy(update={"radio": lossy}))
    three = radio_hold(GameSettings(robots=3, words=8, radio=lossy))
    assert two == 6  # 0.1 ** 6 = 1e-6
    assert three > two


def test_the_odometer_holds_against_a_lossy_radio():
    lossy = RadioSettings(default=RadioFaults(drop=0.1))
    settings = GameSettings(robots=2, words=8, iterations=4000, learner=ODOMETER, radio=lossy)
    result = play_batched(settings, SEEDS[:50])
    assert (result.convergence > 0).all()
    assert result.relapses is not None and not result.relapses.any()
