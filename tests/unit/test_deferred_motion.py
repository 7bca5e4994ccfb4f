"""Moving the bodies while the robots decide: where a game allows it, the world judges an
iteration at once and drives the bodies with its actions after the next turns are out; the
bodies take the same steps, so what the log keeps is what it kept before."""

from dataclasses import astuple

import numpy as np
import pytest

from schemas.runfiles import IterationRecord, LogEntry, entry_values
from schemas.settings import GameSettings
from schemas.task import Task
from world.model import WorldModel, motion_can_wait

IDS = ["leader", "f1", "f2"]


def some_actions(iterations: int, seed: int = 3) -> list[dict[str, int | None]]:
    draws = np.random.default_rng(seed).integers(-1, 6, size=(iterations, len(IDS)))
    return [
        {r: (int(a) if a >= 0 else None) for r, a in zip(IDS, row, strict=True)} for row in draws
    ]


def play(model: WorldModel, actions: list[dict[str, int | None]], start: int = 1):
    """Each iteration's reinforcement and stage, the world process's way: begin (its turns go
    out), then the waiting motion, then the actions judged."""
    judged, stages = [], []
    for iteration, chosen in enumerate(actions, start=start):
        cue, _ = model.begin(iteration, readings=False)
        model.move_deferred()
        stages.append(dict(model.stage))
        judged.append(model.conclude(iteration, cue, chosen))
    return judged, stages


def test_only_a_game_that_reads_and_judges_no_body_lets_the_motion_wait():
    assert motion_can_wait(GameSettings(robots=3, words=2))
    assert not motion_can_wait(GameSettings(robots=3, scenario="context-words"))
    by_motion = Task(appropriate=((0, 0, 0), (1, 1, 1)), judge="motion")
    assert not motion_can_wait(GameSettings(robots=3, words=2, task=by_motion))
    moving = WorldModel(GameSettings(robots=3, scenario="bright-dark-warm"), IDS, physics=True)
    assert not moving.defers_motion


def test_deferred_motion_judges_and_stages_as_the_motion_at_once():
    settings = GameSettings(robots=3, words=2, seed=5, iterations=40)
    actions = some_actions(40)
    now = WorldModel(settings, IDS, physics=True)
    later = WorldModel(settings, IDS, physics=True, defer_motion=True)
    assert later.defers_motion and not now.defers_motion
    assert play(later, actions) == play(now, actions)
    assert len({astuple(stage["leader"]) for stage in play(now, actions)[1]}) > 10


@pytest.mark.parametrize("defer", [False, True])
def test_a_resumed_world_puts_the_bodies_where_the_last_iteration_left_them(defer):
    settings = GameSettings(robots=3, words=2, seed=2, iterations=30)
    actions = some_actions(30, seed=8)
    whole = WorldModel(settings, IDS, physics=True, defer_motion=defer)
    _, stages = play(whole, actions)
    entries = [
        LogEntry.of(
            entry_values(
                IterationRecord(
                    i,
                    0,
                    chosen["leader"] if chosen["leader"] is not None else -1,
                    0,
                    tuple(-1 if chosen[r] is None else chosen[r] for r in IDS[1:]),
                    0,
                    (),
                ),
                missing=(),
                at=0.0,
                poses={r: (p.x_m, p.y_m, p.heading_rad) for r, p in stages[i - 1].items()},
            )
        )
        for i, chosen in enumerate(actions[:20], start=1)
    ]
    resumed = WorldModel(settings, IDS, physics=True, defer_motion=defer)
    resumed.restore(entries)
    resumed.begin(21, readings=False)
    resumed.move_deferred()
    # Placing a body from the log stops it: the stage is close to the run's, not equal.
    for robot_id in IDS:
        here, there, before = resumed.stage[robot_id], stages[20][robot_id], stages[19][robot_id]
        assert np.allclose(astuple(here), astuple(there), atol=0.02)
        assert not np.allclose(astuple(before), astuple(there), atol=0.02)


def test_a_task_changed_mid_run_to_one_judged_by_motion_moves_the_bodies_at_once():
    pair = ["leader", "f1"]
    settings = GameSettings(robots=2, words=2, seed=5, iterations=40)
    by_motion = Task(appropriate=((0, 0), (1, 1)), judge="motion")
    # Both robots spin in place: the motion judged is a spin, appropriate to cue 0.
    actions = [dict.fromkeys(pair, 0) for _ in range(40)]
    now = WorldModel(settings, pair, physics=True)
    later = WorldModel(settings, pair, physics=True, defer_motion=True)
    first_now, first_later = play(now, actions[:20]), play(later, actions[:20])
    now.task_override = later.task_override = by_motion
    assert first_later == first_now
    judged, _ = then = play(later, actions[20:], 21)
    assert then == play(now, actions[20:], 21)
    assert 1 in judged
