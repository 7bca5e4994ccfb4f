"""The bodies of one population arena: every robot the arena holds is a body on its floor,
driven each round by the action it took in its game (standing still when it sat the round out).

A robot that comes to an arena (at the start, or as a migrant) enters at a place drawn for it
and that round; one that leaves is taken off the floor. The floor is the troupe's walled arena
without its furniture, made larger for a large population, so that every robot could stand in
one arena at once. Nothing a population's robots hear or are judged by depends on where the
bodies are, so an arena drives them while its robots decide the next round (as the troupe's
world does), and logs where they stood when each round's turns were dealt (`stage`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

from agents.population import robot_coordinate
from agents.randomness import DecisionSource, Purpose
from schemas.population import ROBOT_PREFIX
from world.physics import ARENA_HEIGHT_M, ARENA_WIDTH_M, ROBOT_LENGTH_M, Arena
from world.poses import Pose

#: Robots a floor of the troupe's size holds at a density the robots can move in; a larger
#: population gets a floor scaled to hold all its robots at that density.
ROBOTS_PER_TROUPE_FLOOR = 32
#: A move after a round: (robot, from arena, to arena).
Move = tuple[int, int, int]


def floor_size(robots: int) -> tuple[float, float]:
    """The floor (width, height in m) of every arena of a population of `robots`."""
    scale = math.sqrt(max(1.0, robots / ROBOTS_PER_TROUPE_FLOOR))
    return ARENA_WIDTH_M * scale, ARENA_HEIGHT_M * scale


def entry_pose(decisions: DecisionSource, robot: int, round_: int, robots: int) -> Pose:
    """Where a robot enters an arena after `round_` (0: at the start): anywhere on the floor
    a body's length from the walls, facing any way."""
    width_m, height_m = floor_size(robots)
    x, y, heading = (
        decisions.uniform(robot_coordinate(robot), round_, Purpose.PLACEMENT, slot)
        for slot in range(3)
    )
    margin = ROBOT_LENGTH_M
    return Pose(
        margin + x * (width_m - 2 * margin),
        margin + y * (height_m - 2 * margin),
        2 * math.pi * heading,
    )


def body_name(robot: int) -> str:
    return f"{ROBOT_PREFIX}{robot}"


class ArenaBodies:
    def __init__(
        self, decisions: DecisionSource, arena: int, members: Iterable[int], *, robots: int
    ) -> None:
        self.decisions, self.arena, self.robots = decisions, arena, robots
        width_m, height_m = floor_size(robots)
        self.floor = Arena(
            [],
            seed=decisions.seed,
            width_m=width_m,
            height_m=height_m,
            furnished=False,
            bump_switches=False,  # a population's robots read no sensors
        )
        self._held: set[int] = set()
        for robot in sorted(members):
            self._enter(robot, entry_pose(decisions, robot, 0, robots))
        #: A round played whose motion waits: (its round, each player's action, the moves
        #: after it).
        self._waiting: tuple[int, dict[int, int], list[Move]] | None = None

    def _enter(self, robot: int, pose: Pose) -> None:
        self.floor.add_robot(body_name(robot), pose)
        self._held.add(robot)

    def _leave(self, robot: int) -> None:
        self.floor.remove_robot(body_name(robot))
        self._held.discard(robot)

    def held(self) -> list[int]:
        return sorted(self._held)

    def stage(self) -> list[list[float]]:
        """Where the robots held stand now (in robot order, rounded): a round's stage, once
        the motion of the round before is done."""
        poses = self.floor.poses()
        return [list(poses.rounded_of(body_name(robot))) for robot in self.held()]

    def played(self, round_: int, actions: Mapping[int, int], moves: Sequence[Move]) -> None:
        """A round is over: its players' actions and the moves after it, done at `move`."""
        self._waiting = (round_, dict(actions), list(moves))

    def move(self) -> None:
        """Drive every robot held for one interval with its action of the round played (the
        ones that sat out stand still), then take the leavers off and let the comers in."""
        if self._waiting is None:
            return
        (round_, actions, moves), self._waiting = self._waiting, None
        self.floor.apply({body_name(robot): actions.get(robot) for robot in self.held()})
        for robot, here, _ in sorted(moves):
            if here == self.arena:
                self._leave(robot)
        for robot, _, to in sorted(moves):
            if to == self.arena:
                self._enter(robot, entry_pose(self.decisions, robot, round_, self.robots))

    def put(self, robot_poses: Mapping[int, Sequence[float]]) -> None:
        """The robots held and where they stand, as a log line said (a resumed arena)."""
        for robot in self.held():
            self._leave(robot)
        for robot, (x_m, y_m, heading_rad) in sorted(robot_poses.items()):
            self._enter(robot, Pose(x_m, y_m, heading_rad))
        self._waiting = None
