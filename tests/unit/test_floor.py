"""The floor: an idealised centralised searcher that knows the task's shape, not the task."""

import numpy as np

from schemas.learner_settings import LearnerSettings
from schemas.settings import GameSettings
from world.engines.batched import play_batched
from world.engines.floor import floor_convergence

SEEDS = np.arange(200)


def test_the_floor_never_tries_a_joint_action_twice_for_a_cue():
    # One cue, 3 robots of 4 actions: 64 joint actions, so the answer comes within 64 tries
    # and convergence (one more sight of the cue after the last failure) within 65.
    settings = GameSettings(robots=3, cues=1, words=2, actions=4, iterations=200)
    convergence = floor_convergence(settings, SEEDS)
    assert (convergence > 0).all() and convergence.max() <= 65
    # Uniform over the 64: the mean try is about 32.5.
    assert 25 < convergence.mean() < 40


def test_the_floor_is_below_every_learner():
    settings = GameSettings(robots=2, words=6, iterations=3000)
    floor = np.median(floor_convergence(settings, SEEDS))
    for name in ("ie", "sweep", "odometer"):
        learner = settings.model_copy(update={"learner": LearnerSettings(name=name)})
        assert floor < np.median(play_batched(learner, SEEDS).convergence)
