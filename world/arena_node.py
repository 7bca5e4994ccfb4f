"""One arena of a distributed population: it holds some of the robots, plays their games
each round, reinforces them, and trades migrants with the other arenas between rounds.

A round: the arena cuts the robots it holds into games and tells each player its part (the
speaker its cue and hearers, a hearer its speaker); the speaker radios its word to the hearers
itself; every player sends the arena its action. The arena judges each game, logs the round,
reinforces the players, and tells every arena which of its robots leave for where. It starts
the next round once every arena has said so for this one: its robots for that round are then
known. The same functions as the in-process engine decide the games, cues and moves.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import Counter
from typing import IO

from agents.randomness import DecisionSource
from bus import keys
from bus.port import BusPort, Sender
from schemas.population import GameRecord, PopulationSettings
from schemas.population_messages import (
    ArenaMoves,
    PopulationAction,
    PopulationEnd,
    PopulationReinforcement,
    PopulationTable,
    PopulationTurn,
)
from world.population import cue_of_game, first_arenas, games_of_round, moves_from
from world.task import task_reinforcement

log = logging.getLogger("talkbots.arena")


def arena_id(number: int) -> str:
    return f"arena-{number}"


class ArenaNode:
    def __init__(
        self,
        bus: BusPort,
        settings: PopulationSettings,
        *,
        run: str,
        arena: int,
        log_file: IO[str] | None = None,
        action_timeout_secs: float = 10.0,
    ) -> None:
        self.bus, self.settings, self.run, self.arena = bus, settings, run, arena
        self.log_file = log_file
        self.action_timeout_secs = action_timeout_secs
        self.decisions = DecisionSource(settings.seed)
        self.task = settings.game.first_task
        self.members = [
            r for r, a in enumerate(first_arenas(settings.robots, settings.arenas)) if a == arena
        ]
        self.counters: Counter[str] = Counter()
        self.present: set[str] = set()
        self.tables: dict[int, PopulationTable] = {}
        self._changed = threading.Condition()
        self._round = 0
        self._awaited: set[int] = set()
        self._actions: dict[int, PopulationAction] = {}
        self._moves: dict[tuple[int, int], ArenaMoves] = {}
        self._senders: dict[str, Sender] = {}

    def connect(self) -> None:
        run = self.run
        self.bus.subscribe(
            keys.arena(run, self.arena, "action/*"), PopulationAction, self.on_action
        )
        self.bus.subscribe(keys.arena(run, keys.ANY, "moves"), ArenaMoves, self.on_moves)
        if self.arena == 0:
            self.bus.subscribe(keys.member(run, keys.ANY, "table"), PopulationTable, self.on_table)
        self.bus.watch_presence(keys.alive(run, keys.ANY), self.on_presence)
        self._moves_sender = self.bus.sender(keys.arena(run, self.arena, "moves"))
        self._end_sender = self.bus.sender(keys.arena(run, self.arena, "end"))
        self.bus.declare_presence(keys.alive(run, arena_id(self.arena)))

    def _send(self, key: str, message: object) -> None:
        sender = self._senders.get(key)
        if sender is None:
            sender = self._senders[key] = self.bus.sender(key)
        sender(message)  # type: ignore[arg-type]

    # -- what comes in ---------------------------------------------------------------------------
    def on_presence(self, key: str, alive: bool) -> None:
        with self._changed:
            (self.present.add if alive else self.present.discard)(keys.last_chunk(key))
            self._changed.notify_all()

    def on_action(self, action: PopulationAction) -> None:
        with self._changed:
            if action.run != self.run or action.arena != self.arena:
                self.counters["foreign_action"] += 1
            elif action.round != self._round or action.robot not in self._awaited:
                self.counters["unexpected_action"] += 1
            else:
                self._awaited.discard(action.robot)
                self._actions[action.robot] = action
                if not self._awaited:
                    self._changed.notify_all()

    def on_moves(self, moves: ArenaMoves) -> None:
        with self._changed:
            self._moves[(moves.round, moves.arena)] = moves
            self._changed.notify_all()

    def on_table(self, table: PopulationTable) -> None:
        with self._changed:
            self.tables[table.robot] = table
            self._changed.notify_all()

    # -- the run ----------------------------------------------------------------------------------
    def wait_for_everyone(self, timeout_secs: float) -> bool:
        """Every robot and every arena present: any robot may come here later."""
        wanted = {f"r{i}" for i in range(self.settings.robots)}
        wanted |= {arena_id(a) for a in range(self.settings.arenas)}
        return self._wait(lambda: wanted <= self.present, timeout_secs)

    def _wait(self, done: object, timeout_secs: float) -> bool:
        deadline = time.monotonic() + timeout_secs
        with self._changed:
            while not done():  # type: ignore[operator]
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(left)
            return True

    def play(self) -> None:
        for round_ in range(1, self.settings.rounds + 1):
            self.play_round(round_)
        end = PopulationEnd(run=self.run, arena=self.arena, rounds=self.settings.rounds)
        self._end_sender(end)

    def play_round(self, round_: int) -> None:
        settings = self.settings
        games = games_of_round(self.decisions, round_, sorted(self.members), settings.game_size)
        cues = [
            cue_of_game(self.decisions, round_, self.arena, g, settings.game.n_cues)
            for g in range(len(games))
        ]
        with self._changed:
            self._round = round_
            self._actions = {}
            self._awaited = {robot for game in games for robot in game}
        for (speaker, *hearers), cue in zip(games, cues, strict=True):
            self._turn(round_, speaker, cue=cue, hearers=tuple(hearers))
            for hearer in hearers:
                self._turn(round_, hearer, speaker=speaker)
        if not self._wait(lambda: not self._awaited, self.action_timeout_secs):
            self.counters["missing_action"] += len(self._awaited)
            log.warning(
                "[arena %d round %d] no action from %s", self.arena, round_, sorted(self._awaited)
            )
        played = [self._judge(game, cue, round_) for game, cue in zip(games, cues, strict=True)]
        moves = moves_from(
            self.decisions,
            round_,
            sorted(self.members),
            self.arena,
            settings.arenas,
            settings.migration,
        )
        self._log(round_, played, moves)
        for game in played:
            for robot in (game.speaker, *game.hearers):
                reinforcement = PopulationReinforcement(
                    run=self.run, round=round_, robot=robot, reinforcement=game.reinforcement
                )
                self._send(keys.member(self.run, robot, "reinforcement"), reinforcement)
        departures = tuple((robot, to) for robot, _, to in moves)
        self._moves_sender(
            ArenaMoves(run=self.run, round=round_, arena=self.arena, departures=departures)
        )
        self._take_moves(round_)

    def _turn(self, round_: int, robot: int, **part: object) -> None:
        turn = PopulationTurn(run=self.run, round=round_, arena=self.arena, robot=robot, **part)  # type: ignore[arg-type]
        self._send(keys.member(self.run, robot, "turn"), turn)

    def _judge(self, game: tuple[int, ...], cue: int, round_: int) -> GameRecord:
        speaker, *hearers = game
        said = self._actions.get(speaker)
        done = [self._actions.get(h) for h in hearers]
        chosen = [None if a is None else a.action for a in (said, *done)]
        return GameRecord(
            arena=self.arena,
            speaker=speaker,
            hearers=tuple(hearers),
            cue=cue,
            action=-1 if said is None else said.action,
            word=-1 if said is None or said.word is None else said.word,
            hearer_actions=tuple(-1 if a is None else a.action for a in done),
            reinforcement=task_reinforcement(self.task, cue, chosen),
        )

    def _log(self, round_: int, games: list[GameRecord], moves: list[tuple[int, int, int]]) -> None:
        if self.log_file is None:
            return
        line = {
            "round": round_,
            "arena": self.arena,
            "games": [game.model_dump(mode="json") for game in games],
            "migrations": [list(move) for move in moves],
        }
        self.log_file.write(json.dumps(line) + "\n")
        self.log_file.flush()

    def _take_moves(self, round_: int) -> None:
        """Wait for every arena's moves of the round, then hold the robots of the next."""
        arenas = range(self.settings.arenas)
        if not self._wait(
            lambda: all((round_, a) in self._moves for a in arenas), self.action_timeout_secs * 3
        ):
            raise TimeoutError(f"arena {self.arena}: not every arena's moves of round {round_}")
        with self._changed:
            found = [self._moves.pop((round_, a)) for a in arenas]
        leaving = {robot for robot, _ in found[self.arena].departures}
        coming = [robot for m in found for robot, to in m.departures if to == self.arena]
        self.members = sorted([r for r in self.members if r not in leaving] + coming)

    def collect_tables(self, timeout_secs: float) -> dict[int, PopulationTable]:
        """Arena 0, at the end: every robot's final tables, as many as came in time."""
        self._wait(lambda: len(self.tables) >= self.settings.robots, timeout_secs)
        with self._changed:
            return dict(self.tables)
