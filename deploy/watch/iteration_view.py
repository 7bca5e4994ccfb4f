"""One iteration as the dashboard draws it: a row of the world's state message, or a line of a
finished run's log (`talkbots dashboard --run-dir`). Plain values, not models: the message
they come from was validated whole, and a model per iteration cost the dashboard more than
validating the message (20 us an iteration against 2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from schemas.messages import WorldState


class RobotPose(NamedTuple):
    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True, slots=True)
class IterationView:
    iteration: int
    cue: int
    #: Each robot's action (None: it did not act in time).
    actions: dict[str, int | None]
    word: int | None
    #: The word each follower heard.
    heard: dict[str, int | None]
    reinforcement: int
    poses: dict[str, RobotPose]


def views_of(state: WorldState) -> list[IterationView]:
    """The rows of a state message, in order."""
    robots = state.robots
    followers = robots[1:]
    views = []
    for row, iteration in enumerate(state.iterations):
        flat = state.poses[row]
        poses = {r: RobotPose(*flat[3 * i : 3 * i + 3]) for i, r in enumerate(robots)}
        views.append(
            IterationView(
                iteration=iteration,
                cue=state.cues[row],
                actions=dict(zip(robots, state.actions[row], strict=True)),
                word=state.words[row],
                heard=dict(zip(followers, state.heard[row], strict=True)),
                reinforcement=state.reinforcements[row],
                poses=poses,
            )
        )
    return views
