"""Where every robot of a population is, round by round, and the round of each robot's last
game: what every arena of a distributed population follows alike, with no word from the others.

Who is where is a pure function of the seed: each round's games and moves are drawn from the
counter-based randomness, given who each arena holds (`world.population`). So an arena follows
every arena's games and moves itself, instead of trading its moves with the others and waiting
for theirs before each round. What a migrant needs to play its games in order, the round of its
game before (played in another arena, perhaps not yet), goes with its turn.

The draws are made for all robots and a block of rounds at once (`RobotDraws`, bit for bit the
scalar draws of `games_of_round` and `moves_from`, which the in-process engine makes): numpy's
cost is per call, and one round's draws for 32 robots cost an arena a fifth of its round.
"""

from __future__ import annotations

import numpy as np

from agents.population import robot_coordinate
from agents.randomness import Purpose, RobotDraws
from world.population import first_arenas

Games = list[tuple[int, ...]]
#: Rounds drawn at once.
BLOCK_ROUNDS = 64


class Itinerary:
    """The population's places at the start of round `round`."""

    def __init__(
        self, seed: int, robots: int, arenas: int, game_size: int, migration: float
    ) -> None:
        self.arenas, self.game_size, self.migration = arenas, game_size, migration
        self.arena_of = first_arenas(robots, arenas)
        #: Per robot, the round of its last game so far (0: none yet).
        self.last_game = [0] * robots
        self.round = 1
        self._draws = RobotDraws(seed, [robot_coordinate(r) for r in range(robots)])
        self._block_start = 0
        self._pairing: list[list[float]] = []
        self._leaving: dict[int, list[tuple[int, float]]] = {}
        self._cut: list[Games] | None = None

    def _drawn(self) -> int:
        """The row of this round in the block of draws, drawing the next block if need be."""
        row = self.round - self._block_start
        if self._block_start and 0 <= row < len(self._pairing):
            return row
        self._block_start, row = self.round, 0
        keys = self._draws.round_keys(np.arange(self.round, self.round + BLOCK_ROUNDS))
        self._pairing = self._draws.uniforms(keys, Purpose.PAIRING).tolist()
        self._leaving = {}
        if self.arenas >= 2 and self.migration > 0.0:
            stay = self._draws.uniforms(keys, Purpose.MIGRATION, 0)
            picks = self._draws.uniforms(keys, Purpose.MIGRATION, 1)
            rows, robots = (stay < self.migration).nonzero()
            for at, robot in zip(rows.tolist(), robots.tolist(), strict=True):
                self._leaving.setdefault(at, []).append((robot, float(picks[at, robot])))
        return row

    def members(self, arena: int) -> list[int]:
        return [robot for robot, here in enumerate(self.arena_of) if here == arena]

    def games(self) -> list[Games]:
        """Every arena's games of this round, as `games_of_round` cuts them."""
        if self._cut is None:
            row = self._drawn()  # before reading the block: it may draw the next one
            keys = self._pairing[row]
            held: list[list[int]] = [[] for _ in range(self.arenas)]
            for robot, here in enumerate(self.arena_of):
                held[here].append(robot)
            size = self.game_size
            self._cut = []
            for robots in held:
                order = sorted(robots, key=lambda robot: (keys[robot], robot))
                games = [tuple(order[g * size : (g + 1) * size]) for g in range(len(order) // size)]
                self._cut.append(games)
        return self._cut

    def advance(self) -> list[tuple[int, int, int]]:
        """End this round: its players' last game is this round, and the robots that move after
        it move ((robot, from, to), as `moves_from` decides). The next round begins."""
        for games in self.games():
            for game in games:
                for robot in game:
                    self.last_game[robot] = self.round
        moves = self._moves()
        for robot, _, to in moves:
            self.arena_of[robot] = to
        self.round += 1
        self._cut = None
        return moves

    def _moves(self) -> list[tuple[int, int, int]]:
        row = self._drawn()
        moves = []
        for robot, pick in self._leaving.get(row, []):
            here = self.arena_of[robot]
            other = min(int(pick * (self.arenas - 1)), self.arenas - 2)
            moves.append((robot, here, other if other < here else other + 1))
        return moves
