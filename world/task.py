"""The instructor of the paper's section 3: cues drawn at random, task-based reinforcement."""

from __future__ import annotations

from collections.abc import Sequence

from agents.randomness import WORLD, DecisionSource, Purpose
from schemas.task import Task


def draw_cue(decisions: DecisionSource, *, iteration: int, cues: int) -> int:
    """The cue of an iteration, uniform over the cues."""
    return min(int(decisions.uniform(WORLD, iteration, Purpose.CUE) * cues), cues - 1)


def task_reinforcement(task: Task, cue: int, actions: Sequence[int | None]) -> int:
    """1 when every robot (leader first) did its appropriate action for the cue, else 0.

    A robot that did not act (None) acted wrongly.
    """
    appropriate = task.appropriate[cue]
    return int(all(done == wanted for done, wanted in zip(actions, appropriate, strict=True)))
