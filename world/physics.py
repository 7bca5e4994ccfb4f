"""The arena in pymunk: walls, robots of the paper's size with two driven wheels.

Each iteration every robot's action sets its wheel speeds for a fixed simulated interval at a
fixed time step. The world reports what happened: pose, wheel travel (shaft encoders) and which
sides bumped into something.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from agents.randomness import WORLD, DecisionSource, Purpose

INCH_M = 0.0254
ROBOT_LENGTH_M = 9 * INCH_M
ROBOT_WIDTH_M = 6 * INCH_M
WHEEL_BASE_M = ROBOT_WIDTH_M
ARENA_WIDTH_M = 3.0
ARENA_HEIGHT_M = 2.0
WALL_RADIUS_M = 0.02
INTERVAL_SECS = 1.0
TIME_STEP_SECS = 1.0 / 50.0
WHEEL_SPEED_M_PER_S = 0.15

#: (left, right) wheel speeds as fractions of WHEEL_SPEED_M_PER_S, by action index.
WHEEL_COMMANDS: tuple[tuple[float, float], ...] = (
    (-1.0, 1.0),  # spin
    (1.0, 1.0),  # straight
    (0.3, 1.0),  # turn-left
    (1.0, 0.3),  # turn-right
    (-1.0, -1.0),  # back-up
    (0.0, 0.0),  # stop
)


def wheel_command(action: int | None) -> tuple[float, float]:
    if action is None or action >= len(WHEEL_COMMANDS):
        return (0.0, 0.0)
    return WHEEL_COMMANDS[action]


@dataclass(frozen=True)
class Pose:
    x_m: float
    y_m: float
    heading_rad: float


@dataclass
class Motion:
    """What happened to one robot during the last interval."""

    encoder_left_m: float = 0.0
    encoder_right_m: float = 0.0
    bump_front: bool = False
    bump_rear: bool = False
    bump_left: bool = False
    bump_right: bool = False


class Arena:
    def __init__(self, robot_ids: list[str], *, seed: int) -> None:
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        corners = [(0, 0), (ARENA_WIDTH_M, 0), (ARENA_WIDTH_M, ARENA_HEIGHT_M), (0, ARENA_HEIGHT_M)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            wall = pymunk.Segment(self.space.static_body, a, b, WALL_RADIUS_M)
            wall.friction = 0.8
            self.space.add(wall)
        self.bodies: dict[str, pymunk.Body] = {}
        self.motion: dict[str, Motion] = {robot_id: Motion() for robot_id in robot_ids}
        decisions = DecisionSource(seed)
        columns = max(1, math.ceil(math.sqrt(len(robot_ids) * 1.5)))
        rows = math.ceil(len(robot_ids) / columns)
        for index, robot_id in enumerate(robot_ids):
            body = pymunk.Body(1.0, pymunk.moment_for_box(1.0, (ROBOT_LENGTH_M, ROBOT_WIDTH_M)))
            column, row = index % columns, index // columns
            body.position = (
                ARENA_WIDTH_M * (column + 0.5) / columns,
                ARENA_HEIGHT_M * (row + 0.5) / rows,
            )
            body.angle = 2 * math.pi * decisions.uniform(WORLD, index, Purpose.PLACEMENT)
            shape = pymunk.Poly.create_box(body, (ROBOT_LENGTH_M, ROBOT_WIDTH_M))
            shape.friction = 0.8
            self.space.add(body, shape)
            self.bodies[robot_id] = body

    def pose(self, robot_id: str) -> Pose:
        body = self.bodies[robot_id]
        x, y = body.position
        return Pose(float(x), float(y), float(body.angle))

    def apply(self, actions: dict[str, int | None]) -> None:
        """Drive every robot with its action's wheel speeds for one interval."""
        for motion in self.motion.values():
            motion.__init__()  # type: ignore[misc]
        steps = round(INTERVAL_SECS / TIME_STEP_SECS)
        for _ in range(steps):
            for robot_id, body in self.bodies.items():
                left, right = wheel_command(actions.get(robot_id))
                left *= WHEEL_SPEED_M_PER_S
                right *= WHEEL_SPEED_M_PER_S
                forward = body.rotation_vector
                body.velocity = forward * ((left + right) / 2)
                body.angular_velocity = (right - left) / WHEEL_BASE_M
                motion = self.motion[robot_id]
                motion.encoder_left_m += abs(left) * TIME_STEP_SECS
                motion.encoder_right_m += abs(right) * TIME_STEP_SECS
            self.space.step(TIME_STEP_SECS)
            for robot_id, body in self.bodies.items():
                self._record_bumps(robot_id, body)

    def _record_bumps(self, robot_id: str, body: pymunk.Body) -> None:
        motion = self.motion[robot_id]

        def on_contact(arbiter: pymunk.Arbiter) -> None:
            for point in arbiter.contact_point_set.points:
                local = body.world_to_local(point.point_a)
                if abs(local.x) >= abs(local.y) * ROBOT_LENGTH_M / ROBOT_WIDTH_M:
                    if local.x > 0:
                        motion.bump_front = True
                    else:
                        motion.bump_rear = True
                elif local.y > 0:
                    motion.bump_left = True
                else:
                    motion.bump_right = True

        body.each_arbiter(on_contact)
