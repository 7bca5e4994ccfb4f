import numpy as np
import pytest

from agents.rules import RULES
from schemas.learner_settings import LearnerSettings
from schemas.radio import RadioFaults, RadioSettings
from schemas.settings import GameSettings
from schemas.task import Task
from world.engines.batched import play_batched
from world.engines.scalar import play

NOISY_AIR = RadioSettings(
    default=RadioFaults(
        drop=0.15,
        burst_enter=0.05,
        burst_leave=0.3,
        late=0.05,
        corrupt=0.05,
        duplicate=0.1,
        reorder=0.3,
    ),
    links={"leader->f2": RadioFaults(drop=0.5)},
)

CONFIGS = [
    dict(robots=3, words=2, radio=NOISY_AIR),
    dict(robots=2, words=40, cues=2, actions=2, radio=NOISY_AIR),
    dict(robots=3, words=300, cues=3, actions=3, leader="bound", radio=NOISY_AIR),
    dict(robots=2, words=2),
    dict(robots=3, words=2, leader="bound"),
    dict(robots=2, words=3, learner=LearnerSettings(name="thompson")),
    dict(robots=4, words=2, learner=LearnerSettings(name="sweep")),
    dict(robots=2, words=4, cues=3, actions=3, learner=LearnerSettings(name="ucb1")),
    dict(robots=3, words=2, learner=LearnerSettings(name="ie-forget", formula="printed")),
    dict(robots=3, words=4, radio=NOISY_AIR, learner=LearnerSettings(name="odometer")),
    dict(robots=3, words=3, leader="bound", learner=LearnerSettings(name="odometer")),
    dict(
        robots=2,
        words=5,
        learner=LearnerSettings(name="odometer"),
        task_change_at=60,
        new_task=Task(appropriate=((1, 1), (0, 0), (2, 2), (3, 3), (4, 4))),
    ),
    dict(
        robots=2,
        words=2,
        learner=LearnerSettings(name="ie-stay"),
        task_change_at=40,
        new_task=Task(appropriate=((0, 1), (1, 0))),
    ),
]


@pytest.mark.parametrize(
    "config",
    CONFIGS,
    ids=lambda c: "-".join(f"{k}={v}" for k, v in c.items() if k not in ("new_task", "radio")),
)
def test_batched_engine_makes_the_scalar_engines_choices_seed_by_seed(config):
    settings = GameSettings(iterations=120, **config)
    seeds = np.arange(100)
    batched = play_batched(settings, seeds, record=True)
    for seed in seeds:
        scalar = play(settings.model_copy(update={"seed": int(seed)}))
        column = int(seed)
        assert [r.cue for r in scalar.records] == batched.cues[:, column].tolist()
        assert [r.leader_action for r in scalar.records] == batched.leader_actions[
            :, column
        ].tolist()
        assert [r.word for r in scalar.records] == batched.words[:, column].tolist()
        assert [list(r.follower_actions) for r in scalar.records] == batched.follower_actions[
            :, column
        ].tolist()
        assert [[-1 if h is None else h for h in r.heard] for r in scalar.records] == (
            batched.heard[:, column].tolist()
        )
        assert [r.reinforcement for r in scalar.records] == batched.reinforcements[
            :, column
        ].astype(int).tolist()
        assert (scalar.convergence_iteration or -1) == batched.convergence[column]
        if settings.task_change_at is not None:
            assert (scalar.relearning_iterations or -1) == batched.relearning[column]


def test_same_seed_same_run():
    settings = GameSettings(robots=3, words=3, seed=11, iterations=80)
    assert [r.as_json() for r in play(settings).records] == [
        r.as_json() for r in play(settings).records
    ]


@pytest.mark.parametrize("leader", ["pair", "bound"])
@pytest.mark.parametrize("learner", sorted(set(RULES) - {"ucb1"}))
def test_every_learner_converges_on_the_papers_task(learner, leader):
    settings = GameSettings(
        robots=2, words=2, leader=leader, learner=LearnerSettings(name=learner), iterations=1500
    )
    result = play_batched(settings, np.arange(200))
    assert np.mean(result.convergence >= 0) >= 0.95


def test_ucb1_learns_the_task_but_never_stops_exploring():
    # UCB1's bonus keeps re-trying failing choices, so the last failure keeps moving: it solves
    # the task most of the time without ever meeting the convergence definition.
    settings = GameSettings(
        robots=2, words=2, learner=LearnerSettings(name="ucb1"), iterations=1500
    )
    result = play_batched(settings, np.arange(200))
    success_late = result.reinforcements[-200:].mean()
    assert success_late > 0.9


def test_divergent_task_is_learned():
    task = Task(appropriate=((0, 1), (1, 0)))  # leader spins while follower goes straight
    settings = GameSettings(robots=2, words=2, task=task, iterations=400)
    assert np.mean(play_batched(settings, np.arange(200)).convergence >= 0) > 0.95


def test_adaptation_relearns_the_papers_changed_task():
    # Section 4.2: after learning, reward leader spin / follower straight on the second cue.
    settings = GameSettings(
        robots=2,
        words=2,
        iterations=800,
        task_change_at=200,
        new_task=Task(appropriate=((0, 0), (0, 1))),
    )
    result = play_batched(settings, np.arange(300))
    assert np.mean(result.convergence >= 0) > 0.95
    assert np.mean(result.relearning >= 0) > 0.9
    first = np.median(result.convergence[result.convergence >= 0])
    again = np.median(result.relearning[result.relearning >= 0])
    assert again >= first


def test_bound_mode_cannot_say_two_things_with_one_action():
    # With words tied to actions, a leader that spins on both cues says the same word on both,
    # so the follower cannot tell them apart: the changed task of section 4.2 is out of reach.
    settings = GameSettings(
        robots=2,
        words=2,
        leader="bound",
        iterations=600,
        task_change_at=200,
        new_task=Task(appropriate=((0, 0), (0, 1))),
    )
    assert np.all(play_batched(settings, np.arange(100)).relearning == -1)


def test_a_troupe_still_converges_at_twenty_percent_packet_loss():
    settings = GameSettings(
        robots=3, words=2, iterations=2000, radio=RadioSettings(default=RadioFaults(drop=0.2))
    )
    result = play_batched(settings, np.arange(200))
    assert np.mean(result.convergence >= 0) > 0.95


def test_with_no_packet_arriving_the_run_completes_on_silence():
    settings = GameSettings(
        robots=2, words=2, iterations=100, radio=RadioSettings(default=RadioFaults(drop=1.0))
    )
    result = play(settings)
    assert all(r.heard == (None,) for r in result.records)
    assert result.convergence_iteration is None
    assert result.troupe.followers[0].learner.tries[settings.silence_row].sum() == 100
