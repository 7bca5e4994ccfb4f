"""Steering the driven robots at every physics step: each one's wheels (its kinematic control
body) move it along its heading, which walls and other robots may have turned.

One pymunk attribute set per robot and step is what the world of 32 robots spent most of its
time on (640 Python setter calls an iteration, about 1.7 ms); pymunk.batch reads and writes every
body's velocity in two calls instead. For a few robots the setters are cheaper than numpy's
fixed cost, so both ways are kept: they give the same velocities.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pymunk
import pymunk.batch

#: From this many driven robots on, steer them in bulk.
BULK_FROM = 8
#: A batch record of ANGLE | VELOCITY: angle, vx, vy.
_READ = pymunk.batch.BodyFields.ANGLE | pymunk.batch.BodyFields.VELOCITY
_WRITE = pymunk.batch.BodyFields.VELOCITY

#: A driven robot: its body, its control body, and its forward speed (m/s).
Driven = tuple[pymunk.Body, pymunk.Body, float]


def steering(space: pymunk.Space, driven: list[Driven]) -> Callable[[], None]:
    """What to call before each step of this interval to keep every driven robot on its
    heading."""
    if len(driven) < BULK_FROM:
        return lambda: _steer_one_by_one(driven)
    return _bulk_steering(space, driven)


def _steer_one_by_one(driven: list[Driven]) -> None:
    # The same products as Vec2d's `*`, without its isinstance check against numbers.Real
    # (an abstract class): a quarter of a 3-robot interval's physics.
    for body, control, forward_m_per_s in driven:
        x, y = body.rotation_vector
        control.velocity = (x * forward_m_per_s, y * forward_m_per_s)


def _bulk_steering(space: pymunk.Space, driven: list[Driven]) -> Callable[[], None]:
    ids = pymunk.batch.Buffer()
    pymunk.batch.get_space_bodies(space, pymunk.batch.BodyFields.BODY_ID, ids)
    # Records come in the space's own order of bodies, which only adding or removing one
    # changes: within an interval it holds.
    row_of = {
        int(body_id): row for row, body_id in enumerate(np.frombuffer(ids.int_buf(), np.int64))
    }
    bodies = np.array([row_of[body.id] for body, _, _ in driven])
    controls = np.array([row_of[control.id] for _, control, _ in driven])
    speeds = np.array([forward for _, _, forward in driven])
    read, write = pymunk.batch.Buffer(), pymunk.batch.Buffer()

    def steer() -> None:
        read.clear()
        pymunk.batch.get_space_bodies(space, _READ, read)
        records = np.frombuffer(read.float_buf(), np.float64).reshape(-1, 3)
        velocities = records[:, 1:].copy()
        angles = records[bodies, 0]
        velocities[controls, 0] = np.cos(angles) * speeds
        velocities[controls, 1] = np.sin(angles) * speeds
        write.set_float_buf(velocities.ravel())
        pymunk.batch.set_space_bodies(space, _WRITE, write)

    return steer
