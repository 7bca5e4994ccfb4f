"""What runs at every physics step of an interval: each driven robot's wheels (its kinematic
control body) steered along its heading, which walls and other robots may have turned, then
chipmunk's step.

Both call chipmunk through pymunk's own cffi library, not through pymunk's Python API: the
interval's steps were more than half of the world's CPU, and most of that was pymunk's Python
around each call (a Vec2d built for every heading read, a `__setattr__` hook and an assert for
every velocity set, the wrapper's bookkeeping around every step). The same calls in the same
order, so the bodies move exactly as through pymunk's API (`tests/unit/test_physics.py`). An
interval of 3 robots took about 180 -> 112 us, of 32 1,760 -> 1,250 and of 64 4,300 -> 3,460
(in-process, the trees before and after alternated; docs/benchmarks.md).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pymunk
from pymunk._chipmunk import lib

#: A driven robot: its body, its control body, and its forward speed (m/s).
Driven = tuple[pymunk.Body, pymunk.Body, float]


def steering(driven: list[Driven]) -> Callable[[], None]:
    """What to call before each step of this interval to keep every driven robot on its
    heading: its control body's velocity set to its forward speed along the body's heading."""
    cells = [(body._body, control._body, forward) for body, control, forward in driven]
    rotation_of, set_velocity = lib.cpBodyGetRotation, lib.cpBodySetVelocity

    def steer() -> None:
        for body, control, forward in cells:
            rotation = rotation_of(body)
            set_velocity(control, (rotation.x * forward, rotation.y * forward))

    return steer


@contextmanager
def stepping(space: pymunk.Space) -> Iterator[Callable[[float], None]]:
    """A step function for one interval, chipmunk's own. What pymunk's `Space.step` does
    around it is done once for the interval: bodies added since the last step are checked by
    one step of pymunk's, the space is locked (a callback that adds or removes something has it
    deferred, as pymunk defers it), and nothing may be left deferred at the end: the arena's
    callbacks only read."""
    if space._bodies_to_check:
        space.step(0.0)  # pymunk's checks of the bodies added; chipmunk skips a step of 0
    cp_space, step = space._space, lib.cpSpaceStep
    space._locked = True
    try:
        yield lambda dt: step(cp_space, dt)
    finally:
        space._locked = False
    if space._add_later or space._remove_later or space._post_step_callbacks:
        raise RuntimeError("a physics callback changed the space during an interval")
