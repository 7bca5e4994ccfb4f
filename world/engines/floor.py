"""The floor beside the learners: an idealised centralised searcher.

One planner picks every robot's action for the cue it is shown. It knows the task's shape (each
cue has exactly one right action for each robot, no two cues share a robot's right action, the
reinforcement is deterministic) but not the task. So it never repeats a joint action that failed
for a cue, never tries an action another cue was solved with, and repeats a solved cue's answer;
among what is left it picks uniformly. No decentralised learner that sees only the team's
reinforcement can expect to do better on such a task; words play no part (the planner needs
none). Same cues as the engines (the counter-based draws of the world), many seeds at once.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from agents.randomness import WORLD, BatchedDecisionSource, Purpose
from schemas.settings import GameSettings
from world.convergence import batched_convergence_iteration

#: The planner's draws get a robot coordinate of their own.
PLANNER = WORLD - 1


def floor_convergence(
    settings: GameSettings, seeds: npt.NDArray[np.int64]
) -> npt.NDArray[np.int64]:
    """Per seed, the planner's convergence iteration on the settings' first task (-1: none
    within the settings' iterations)."""
    seeds = np.asarray(seeds, dtype=np.int64)
    batch, rows = len(seeds), np.arange(len(seeds))
    decisions = BatchedDecisionSource(seeds)
    cues, actions, robots = settings.n_cues, settings.n_actions, settings.robots
    task = np.array(settings.first_task.appropriate, dtype=np.int64)
    places = actions ** np.arange(robots)[::-1]
    configs = actions**robots
    digits = (np.arange(configs)[:, None] // places) % actions
    answer = task @ places
    untried = np.ones((batch, cues, configs), dtype=bool)
    solved = np.zeros((batch, cues), dtype=bool)
    claimed = np.zeros((batch, robots, actions), dtype=bool)
    every_robot = np.arange(robots)
    rewarded = np.zeros((settings.iterations, batch), dtype=bool)
    shown = np.zeros((settings.iterations, batch), dtype=np.int64)
    for iteration in range(1, settings.iterations + 1):
        draw = decisions.uniform(WORLD, iteration, Purpose.CUE)
        cue = np.minimum((draw * cues).astype(np.int64), cues - 1)
        free = ~np.any(claimed[:, every_robot, digits], axis=-1)
        open_ = untried[rows, cue] & free
        open_ = np.where(open_.any(axis=-1, keepdims=True), open_, untried[rows, cue])
        count = open_.sum(axis=-1)
        pick = np.minimum(
            (decisions.uniform(PLANNER, iteration, Purpose.CHOICE) * count).astype(np.int64),
            np.maximum(count - 1, 0),
        )
        tried = np.argmax(np.cumsum(open_, axis=-1) > pick[:, None], axis=-1)
        known = solved[rows, cue]
        success = known | (tried == answer[cue])
        searching = ~known
        untried[rows[searching], cue[searching], tried[searching]] = False
        newly = success & searching
        solved[rows[newly], cue[newly]] = True
        for robot in every_robot:
            claimed[rows[newly], robot, task[cue[newly], robot]] = True
        rewarded[iteration - 1] = success
        shown[iteration - 1] = cue
    return batched_convergence_iteration(rewarded, shown, n_cues=cues)
