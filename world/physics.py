"""The arena in pymunk: walls, a bookcase, lit and heated zones, and robots of the paper's size
(about 9 x 6 inches) with two driven wheels.

Each iteration every robot's action sets its wheel speeds for a fixed simulated interval at a
fixed time step. The world reports what happened: pose, wheel travel (shaft encoders), which
sides bumped into something, the light and heat where the robot stands and how many other
robots its infra-red detector sees.
"""

from __future__ import annotations

import functools
import math
from collections import Counter
from dataclasses import dataclass, replace
from typing import NamedTuple

import pymunk
from pymunk._chipmunk import ffi, lib

from agents.randomness import WORLD, DecisionSource, Purpose
from world import steering
from world.poses import POSE_DECIMALS, Pose, PoseTable
from world.steering import Driven, ReadPoses, stepping

INCH_M = 0.0254
ROBOT_LENGTH_M = 9 * INCH_M
ROBOT_WIDTH_M = 6 * INCH_M
WHEEL_BASE_M = ROBOT_WIDTH_M
ARENA_WIDTH_M = 3.0
ARENA_HEIGHT_M = 2.0
WALL_RADIUS_M = 0.02
#: The bookcase: a static box (centre, size) against which robots bump.
BOOKCASE_CENTRE_M = (2.65, 1.0)
BOOKCASE_SIZE_M = (0.3, 0.6)
INFRARED_RANGE_M = 0.5
WHEEL_FORCE_N = 50.0
#: Bump switches are read every this many steps (10 times a second), not every step: reading
#: contacts costs more than stepping, and a bump lasts longer than a tenth of a second.
BUMP_SAMPLE_STEPS = 2
ROBOT_COLLISION_TYPE = 1
WHEEL_TORQUE_NM = 5.0
INTERVAL_SECS = 1.0
TIME_STEP_SECS = 1.0 / 20.0
WHEEL_SPEED_M_PER_S = 0.15

#: A control body's velocity before its steering sets one: chipmunk's vector, built once.
STILL = ffi.new("cpVect *", (0.0, 0.0))[0]
#: (left, right) wheel speeds as fractions of WHEEL_SPEED_M_PER_S, by action index.
WHEEL_COMMANDS: tuple[tuple[float, float], ...] = (
    (-1.0, 1.0),  # spin
    (1.0, 1.0),  # straight
    (0.3, 1.0),  # turn-left
    (1.0, 0.3),  # turn-right
    (-1.0, -1.0),  # back-up
    (0.0, 0.0),  # stop
)

#: What one robot puts in the space: its body, its shape, its wheels' control body, and the
#: two joints between them.
RobotParts = tuple[pymunk.Body, pymunk.Shape, pymunk.Body, pymunk.Constraint, pymunk.Constraint]


def pose_of(body: pymunk.Body) -> Pose:
    """A body's pose through chipmunk's getters: pymunk's properties build a Vec2d for every
    position read."""
    position = lib.cpBodyGetPosition(body._body)
    return Pose(position.x, position.y, lib.cpBodyGetAngle(body._body))


def wheel_command(action: int | None) -> tuple[float, float]:
    if action is None or action >= len(WHEEL_COMMANDS):
        return (0.0, 0.0)
    return WHEEL_COMMANDS[action]


@functools.cache  # a handful: the actions times the manners of a compositional task
def wheels_for(action: int | None, factor: float, steps: int) -> Wheels:
    """An action's wheels at a speed factor, for an interval of `steps` time steps."""
    left, right = wheel_command(action)
    left *= WHEEL_SPEED_M_PER_S * factor
    right *= WHEEL_SPEED_M_PER_S * factor
    travelled = steps * TIME_STEP_SECS
    motion = Motion(encoder_left_m=abs(left) * travelled, encoder_right_m=abs(right) * travelled)
    return Wheels((right - left) / WHEEL_BASE_M, (left + right) / 2, motion)


@dataclass(frozen=True)
class Motion:
    """What happened to one robot during the last interval (shared by the robots that drove
    alike and bumped nothing: a bump makes the robot a Motion of its own)."""

    encoder_left_m: float = 0.0
    encoder_right_m: float = 0.0
    bump_front: bool = False
    bump_rear: bool = False
    bump_left: bool = False
    bump_right: bool = False


class Wheels(NamedTuple):
    """An action's wheels for one interval: the control body's spin (rad/s), the forward
    speed (m/s) it drags the body along its heading with, and the motion's wheel travel."""

    spin: float
    forward: float
    motion: Motion


@dataclass(frozen=True)
class Zone:
    """An axis-aligned area with its light level and heat (0..1)."""

    name: str
    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    light_level: float
    heat_level: float

    def contains(self, x_m: float, y_m: float) -> bool:
        return self.x_min_m <= x_m < self.x_max_m and self.y_min_m <= y_m < self.y_max_m


#: Three bands across the arena: bright, dark, warm (the paper's example: "when in the bright
#: area, the robot moves to the dark area; after being in the dark area, ... to the warm area").
ZONES = (
    Zone("bright", 0.0, 1.0, 0.0, ARENA_HEIGHT_M, light_level=0.9, heat_level=0.2),
    Zone("dark", 1.0, 2.0, 0.0, ARENA_HEIGHT_M, light_level=0.1, heat_level=0.2),
    Zone("warm", 2.0, ARENA_WIDTH_M, 0.0, ARENA_HEIGHT_M, light_level=0.5, heat_level=0.9),
)


def zone_at(x_m: float, y_m: float) -> Zone | None:
    return next((zone for zone in ZONES if zone.contains(x_m, y_m)), None)


def zone_named(name: str) -> Zone:
    return next(zone for zone in ZONES if zone.name == name)


def column_poses(count: int, *, x_m: float, heading_rad: float) -> list[Pose]:
    """Robots side by side in a column across the arena, all facing one way."""
    margin = 0.2
    span = ARENA_HEIGHT_M - 2 * margin
    return [Pose(x_m, margin + span * (i + 0.5) / count, heading_rad) for i in range(count)]


class Arena:
    """The floor of the troupe's world (`furnished`: the bookcase, where the zones are), or a
    bare walled floor of another size (a population's arena). Without `bump_switches` the
    robots' contacts are not read (the bodies move the same): only a robot's readings report
    them, and a game whose turns carry no readings need not pay for them."""

    def __init__(
        self,
        robot_ids: list[str],
        *,
        seed: int,
        interval_secs: float = INTERVAL_SECS,
        width_m: float = ARENA_WIDTH_M,
        height_m: float = ARENA_HEIGHT_M,
        furnished: bool = True,
        bump_switches: bool = True,
    ) -> None:
        self.interval_secs = interval_secs
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        corners = [(0, 0), (width_m, 0), (width_m, height_m), (0, height_m)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            wall = pymunk.Segment(self.space.static_body, a, b, WALL_RADIUS_M)
            wall.friction = 0.8
            self.space.add(wall)
        if furnished:
            bookcase = pymunk.Poly.create_box(self.space.static_body, BOOKCASE_SIZE_M)
            bookcase_body_offset = pymunk.Transform.translation(*BOOKCASE_CENTRE_M)
            bookcase = pymunk.Poly(
                self.space.static_body, bookcase.get_vertices(), transform=bookcase_body_offset
            )
            bookcase.friction = 0.8
            self.space.add(bookcase)
        self.bodies: dict[str, pymunk.Body] = {}
        self.controls: dict[str, pymunk.Body] = {}
        #: What each robot added to the space, to take out again when it leaves.
        self._parts: dict[str, RobotParts] = {}
        #: Reads every robot's pose in one C call; made again when the robots change.
        self._pose_reader: tuple[dict[str, int], ReadPoses] | None = None
        self.robot_of_shape: dict[pymunk.Shape, str] = {}
        #: Contacts now touching a robot: the (robot, switch) pairs each one presses.
        self.touching: dict[tuple[pymunk.Shape, pymunk.Shape], list[tuple[str, str]]] = {}
        #: How many of those contacts press each (robot, switch): the ones above 0 are pressed.
        self.pressing: Counter[tuple[str, str]] = Counter()
        # Contacts are read when they begin and end, not every step: callbacks per step cost
        # more than the step itself in a crowded arena. Without bump switches, not at all: the
        # callbacks were a quarter of an interval of 32 robots.
        self.bump_switches = bump_switches
        if bump_switches:
            self.space.on_collision(
                ROBOT_COLLISION_TYPE, None, begin=self._on_touch, separate=self._on_part
            )
        self.motion: dict[str, Motion] = {}
        decisions = DecisionSource(seed)
        columns = max(1, math.ceil(math.sqrt(len(robot_ids) * 1.5)))
        rows = math.ceil(len(robot_ids) / columns)
        for index, robot_id in enumerate(robot_ids):
            column, row = index % columns, index // columns
            x_m, y_m = width_m * (column + 0.5) / columns, height_m * (row + 0.5) / rows
            angle = 2 * math.pi * decisions.uniform(WORLD, index, Purpose.PLACEMENT)
            self.add_robot(robot_id, Pose(x_m, y_m, angle))

    def add_robot(self, robot_id: str, pose: Pose) -> None:
        """A robot's body at `pose`, at rest, its wheels still."""
        body = pymunk.Body(1.0, pymunk.moment_for_box(1.0, (ROBOT_LENGTH_M, ROBOT_WIDTH_M)))
        body.position = (pose.x_m, pose.y_m)
        body.angle = pose.heading_rad
        shape = pymunk.Poly.create_box(body, (ROBOT_LENGTH_M, ROBOT_WIDTH_M))
        shape.friction = 0.8
        shape.collision_type = ROBOT_COLLISION_TYPE
        self.robot_of_shape[shape] = robot_id
        # The wheels: a kinematic control body drags the robot through velocity-only
        # joints of bounded force (pymunk's tank example), so walls can stop it.
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = body.position
        pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        pivot.max_bias, pivot.max_force = 0.0, WHEEL_FORCE_N
        gear = pymunk.GearJoint(control, body, 0.0, 1.0)
        gear.error_bias, gear.max_bias, gear.max_force = 0.0, 0.0, WHEEL_TORQUE_NM
        self.space.add(body, shape, control, pivot, gear)
        self.bodies[robot_id] = body
        self.controls[robot_id] = control
        self._parts[robot_id] = (body, shape, control, pivot, gear)
        self.motion[robot_id] = Motion()
        self._pose_reader = None

    def remove_robot(self, robot_id: str) -> None:
        """A robot leaves the floor: its body, and the switches its contacts pressed."""
        body, shape, control, pivot, gear = self._parts.pop(robot_id)
        for contact in [pair for pair in self.touching if shape in pair]:
            self._release(contact)
        self.space.remove(body, shape, control, pivot, gear)
        del self.robot_of_shape[shape], self.bodies[robot_id]
        del self.controls[robot_id], self.motion[robot_id]
        self._pose_reader = None

    def pose(self, robot_id: str) -> Pose:
        return pose_of(self.bodies[robot_id])

    def poses(self) -> PoseTable:
        """Every robot's pose: in one C call where `make` built it, else through chipmunk's
        single getters (pymunk's batch read cost more than those at any troupe size: 3 robots
        14 -> 4.4 us, 32 robots 54 -> 42, in-process; docs/benchmarks.md)."""
        native = steering.native_steps  # read here: tests take it away
        if native is None:
            return PoseTable.of({robot_id: pose_of(body) for robot_id, body in self.bodies.items()})
        if self._pose_reader is None:
            index = {robot_id: i for i, robot_id in enumerate(self.bodies)}
            reader = native.pose_reader(list(self.bodies.values()), POSE_DECIMALS)
            self._pose_reader = (index, reader)
        index, read = self._pose_reader
        return PoseTable(index, *read())

    def place(self, robot_id: str, pose: Pose) -> None:
        body = self.bodies[robot_id]
        body.position = (pose.x_m, pose.y_m)
        body.angle = pose.heading_rad
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        control = self.controls[robot_id]
        control.velocity, control.angular_velocity = (0.0, 0.0), 0.0

    def zone_of(self, robot_id: str) -> Zone | None:
        pose = self.pose(robot_id)
        return zone_at(pose.x_m, pose.y_m)

    def infrared_count(self, robot_id: str) -> int:
        """Other robots within infra-red range."""
        return self.infrared_counts()[robot_id]

    def infrared_counts(self) -> dict[str, int]:
        """Every robot's count of others within infra-red range, from one pass over the
        pairs (asking robot by robot walked n^2 pymunk vectors: 2.8 ms of 32 robots' 4)."""
        positions = [tuple(body.position) for body in self.bodies.values()]
        counts = dict.fromkeys(self.bodies, 0)
        names = list(self.bodies)
        reach = INFRARED_RANGE_M
        for i, (x, y) in enumerate(positions):
            for j in range(i + 1, len(positions)):
                if math.hypot(positions[j][0] - x, positions[j][1] - y) <= reach:
                    counts[names[i]] += 1
                    counts[names[j]] += 1
        return counts

    def apply(
        self, actions: dict[str, int | None], *, speeds: dict[str, float] | None = None
    ) -> None:
        """Drive every robot with its action's wheel speeds for one interval, each scaled by
        the robot's speed factor where one is given (the manner of a compositional action)."""
        factors = speeds or {}
        steps = round(self.interval_secs / TIME_STEP_SECS)
        # The wheel speeds hold for the whole interval: only the heading that the forward
        # speed follows changes from step to step, and `stepping` keeps each robot on it.
        driven: list[Driven] = []
        # Chipmunk's setters, as pymunk's properties call them, without their Python around.
        set_velocity, set_spin = lib.cpBodySetVelocity, lib.cpBodySetAngularVelocity
        motion = self.motion
        for robot_id, body in self.bodies.items():
            wheels = wheels_for(actions.get(robot_id), factors.get(robot_id, 1.0), steps)
            control = self.controls[robot_id]
            set_velocity(control._body, STILL)
            set_spin(control._body, wheels.spin)
            if wheels.forward != 0:
                driven.append((body, control, wheels.forward))
            motion[robot_id] = wheels.motion
        pressed: set[tuple[str, str]] = set()
        with stepping(self.space, driven) as advance:
            if self.bump_switches:  # read after every BUMP_SAMPLE_STEPS steps, and the last
                for first in range(0, steps, BUMP_SAMPLE_STEPS):
                    advance(min(BUMP_SAMPLE_STEPS, steps - first), TIME_STEP_SECS)
                    pressed.update(self.pressing)
            else:
                advance(steps, TIME_STEP_SECS)
        bumped: dict[str, dict[str, bool]] = {}
        for robot_id, side in pressed:
            bumped.setdefault(robot_id, {})[side] = True
        for robot_id, sides in bumped.items():
            motion[robot_id] = replace(motion[robot_id], **sides)

    def _on_touch(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        """A robot's switch closes when a contact begins; it stays closed until it separates."""
        # The arbiter's shapes and points read once: each read builds new pymunk objects, and
        # 32 robots in a crowd begin about 15 contacts an interval.
        shapes = arbiter.shapes
        points: list[pymunk.Vec2d] | None = None
        sides = []
        for shape in shapes:
            robot_id = self.robot_of_shape.get(shape)
            if robot_id is None:
                continue
            if points is None:
                points = [point.point_a for point in arbiter.contact_point_set.points]
            to_local = self.bodies[robot_id].world_to_local
            sides += [(robot_id, bump_side(to_local(point))) for point in points]
        self._release(shapes)
        self.touching[shapes] = sides
        self.pressing.update(sides)

    def _on_part(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._release(arbiter.shapes)

    def _release(self, shapes: tuple[pymunk.Shape, pymunk.Shape]) -> None:
        """A contact ends: the switches it pressed are pressed by one contact fewer (reading
        the switches walks the pressed ones, not every contact, every sample: 32 robots in a
        crowd had about a hundred contacts)."""
        pressing = self.pressing
        for pair in self.touching.pop(shapes, ()):
            pressing[pair] -= 1
            if not pressing[pair]:
                del pressing[pair]


def bump_side(local: pymunk.Vec2d) -> str:
    """Which of the four bump switches a contact point (in the robot's frame) presses."""
    if abs(local.x) >= abs(local.y) * ROBOT_LENGTH_M / ROBOT_WIDTH_M:
        return "bump_front" if local.x > 0 else "bump_rear"
    return "bump_left" if local.y > 0 else "bump_right"
