"""One arena of a distributed population: it holds some of the robots, plays their games
each round, reinforces them, and trades migrants with the other arenas between rounds.

A round: the arena cuts the robots it holds into games and tells each player its part (the
speaker its cue and hearers, a hearer its speaker, each the round of its game before); the
speaker radios its word to the hearers itself; every player sends the arena its action. The
arena judges each game, logs the round and reinforces the players. Which robots it holds next
it knows without a word from the other arenas: it follows every arena's games and moves
(`world.itinerary`), drawn as the in-process engine draws them. So the arenas go at their own
pace; a migrant plays its games in order, waiting on its last arena if need be.

Faults, and how each is taken up: docs/populations.md, "Faults".
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import IO, Any

from agents.randomness import DecisionSource
from bus import keys
from bus.port import BusPort, Sender
from schemas.messages import Message
from schemas.population import GameRecord, PopulationSettings
from schemas.population_messages import (
    ArenaLog,
    PopulationAction,
    PopulationEnd,
    PopulationHistory,
    PopulationRecover,
    PopulationReinforcement,
    PopulationTable,
    PopulationTurn,
)
from world.arena_bodies import ArenaBodies
from world.itinerary import Itinerary
from world.population import actions_of, cue_of_game, games_played, judged, round_line

log = logging.getLogger("talkbots.arena")
#: A robot that came from another arena may wait on that arena's round before it acts here:
#: its action is awaited this many times as long.
ARRIVAL_WAIT_FACTOR = 3
#: How soon an arena told to stop notices it while it waits.
STOP_CHECK_SECS = 0.25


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
        logged: list[dict[str, Any]] | None = None,
        observers: int = 0,
    ) -> None:
        self.bus, self.settings, self.run, self.arena = bus, settings, run, arena
        self.log_file, self.observers = log_file, observers
        self.action_timeout_secs = action_timeout_secs
        self.decisions = DecisionSource(settings.seed)
        # Built once: settings.game validates a GameSettings each time it is read.
        self.game = settings.game
        self.task = self.game.first_task
        self.itinerary = Itinerary(
            settings.seed, settings.robots, settings.arenas, settings.game_size, settings.migration
        )
        #: The robots that came here after the round before.
        self.arrived: set[int] = set()
        self.bodies = ArenaBodies(
            self.decisions, arena, self.itinerary.members(arena), robots=settings.robots
        )
        self.counters: Counter[str] = Counter()
        self.present: set[str] = set()
        self.tables: dict[int, PopulationTable] = {}
        #: Every round logged here: (round, games), for robots recovering their past.
        self.history: list[tuple[int, list[GameRecord]]] = []
        self.logged = logged or []
        self._changed = threading.Condition()
        self._round = 0
        self._awaited: set[int] = set()
        self._actions: dict[int, PopulationAction] = {}
        self._turns: dict[int, PopulationTurn] = {}
        #: Reinforcements that go with a robot's next turn: robot -> (round, reinforcement).
        self._carried: dict[int, tuple[int, int]] = {}
        self._senders: dict[str, Sender] = {}
        self.stopping = threading.Event()
        #: Arena 0: the other arenas' logs, sent at the end.
        self.logs: dict[int, list[str]] = {}

    def connect(self) -> None:
        run = self.run
        subscribe = self.bus.subscribe
        subscribe(keys.arena(run, self.arena, "action/*"), PopulationAction, self.on_action)
        subscribe(keys.member(run, keys.ANY, "recover"), PopulationRecover, self.on_recover)
        if self.arena == 0:
            subscribe(keys.member(run, keys.ANY, "table"), PopulationTable, self.on_table)
            subscribe(keys.arena(run, keys.ANY, "log"), ArenaLog, self.on_log)
        self.bus.watch_presence(keys.alive(run, keys.ANY), self.on_presence)
        self.bus.declare_presence(keys.alive(run, arena_id(self.arena)))

    def _send(self, key: str, message: Message) -> None:
        sender = self._senders.get(key)
        if sender is None:
            sender = self._senders[key] = self.bus.sender(key)
        sender(message)

    # -- what comes in ---------------------------------------------------------------------------
    def on_presence(self, key: str, alive: bool) -> None:
        who = keys.last_chunk(key)
        with self._changed:
            (self.present.add if alive else self.present.discard)(who)
            self._changed.notify_all()

    def _turn_again(self, robot: int) -> PopulationTurn:
        turn = self._turns[robot]
        speaker = self._actions.get(turn.speaker) if turn.speaker is not None else None
        if speaker is None or speaker.word is None:
            return turn
        return turn.model_copy(update={"word": speaker.word})

    def on_action(self, action: PopulationAction) -> None:
        with self._changed:
            if action.run != self.run or action.arena != self.arena:
                self.counters["foreign_action"] += 1
            elif action.round != self._round or action.robot not in self._turns:
                self.counters["unexpected_action"] += 1
            elif action.robot not in self._awaited:
                self.counters["duplicate_action"] += 1
            else:
                self._awaited.discard(action.robot)
                self._actions[action.robot] = action
                if not self._awaited:
                    self._changed.notify_all()

    def on_log(self, log_of: ArenaLog) -> None:
        with self._changed:
            self.logs[log_of.arena] = list(log_of.lines)
            self._changed.notify_all()

    def send_log(self, lines: list[str], *, linger_secs: float) -> None:
        """After the last round: this arena's whole log to arena 0, staying until arena 0 has
        left (it leaves once it has every log) so the message is not lost with the session."""
        self._send(
            keys.arena(self.run, self.arena, "log"),
            ArenaLog(run=self.run, arena=self.arena, lines=tuple(lines)),
        )
        self._wait(lambda: arena_id(0) not in self.present, linger_secs)

    def collect_logs(self, own: list[str], timeout_secs: float) -> dict[int, list[str]]:
        """Arena 0, at the end: every arena's log lines, its own included."""
        others = set(range(1, self.settings.arenas))
        self._wait(lambda: others <= set(self.logs), timeout_secs)
        with self._changed:
            return {0: own, **self.logs}

    def on_table(self, table: PopulationTable) -> None:
        with self._changed:
            self.tables[table.robot] = table
            self._changed.notify_all()

    def on_recover(self, ask: PopulationRecover) -> None:
        if ask.before is None:
            with self._changed:
                turn = self._turn_again(ask.robot) if ask.robot in self._awaited else None
            if turn is not None:
                self.counters["turns_sent_again"] += 1
                self._send(keys.member(self.run, ask.robot, "turn"), turn)
            return
        with self._changed:
            games = games_played(self.history, ask.robot, after=ask.after, before=ask.before)
        history = PopulationHistory(
            run=self.run, robot=ask.robot, arena=self.arena, before=ask.before, games=games
        )
        self._send(keys.member(self.run, ask.robot, "history"), history)

    # -- the run ----------------------------------------------------------------------------------
    def wait_for_everyone(self, timeout_secs: float) -> bool:
        """Every robot and every arena present: any robot may come here later."""
        wanted = {f"r{i}" for i in range(self.settings.robots)}
        wanted |= {arena_id(a) for a in range(self.settings.arenas)}

        def everyone() -> bool:
            watching = sum(who.startswith("dashboard-") for who in self.present)
            return wanted <= self.present and watching >= self.observers

        return self._wait(everyone, timeout_secs)

    def _wait(self, done: Callable[[], bool], timeout_secs: float) -> bool:
        """Whether `done` came true in time; False at once when the arena is told to stop."""
        deadline = time.monotonic() + timeout_secs
        with self._changed:
            while not done():
                left = deadline - time.monotonic()
                if left <= 0 or self.stopping.is_set():
                    return False
                # In slices: a signal sets `stopping` without notifying (it cannot take the lock).
                self._changed.wait(min(left, STOP_CHECK_SECS))
            return True

    def play(self, *, pace_hz: float | None = None) -> None:
        stop = self.stopping
        first = self._take_up() + 1
        period = 1.0 / pace_hz if pace_hz else 0.0
        for round_ in range(first, self.settings.rounds + 1):
            if stop.is_set():
                log.warning(
                    "[run %s arena %d] stopped before round %d", self.run, self.arena, round_
                )
                return
            begun = time.monotonic()
            self.play_round(round_)
            if period:
                stop.wait(max(0.0, period - (time.monotonic() - begun)))
        self._send(
            keys.arena(self.run, self.arena, "end"),
            PopulationEnd(run=self.run, arena=self.arena, rounds=self.settings.rounds),
        )

    def _take_up(self) -> int:
        """A resumed arena: its history from its log, every robot's place followed again to
        the round after the last logged (checked against the log), that round's reinforcement
        said again; the last round logged (0: none)."""
        if not self.logged:
            return 0
        moves: list[tuple[int, int, int]] = []
        for line in self.logged:
            round_ = int(line["round"])
            held = [int(robot) for robot in line["members"]]
            if round_ != self.itinerary.round or held != self.itinerary.members(self.arena):
                raise ValueError(
                    f"arena {self.arena}: its log's round {round_} is not this population's "
                    f"(robots {held}, expected round {self.itinerary.round} with "
                    f"{self.itinerary.members(self.arena)})"
                )
            games = [GameRecord.model_validate(g, strict=False) for g in line["games"]]
            self.history.append((round_, games))
            moves = self._advance()
        last = self.logged[-1]
        if len(last.get("poses", ())) != len(last["members"]):
            raise ValueError(f"arena {self.arena}: its log's round {last['round']} has no poses")
        self.bodies.put(dict(zip(last["members"], last["poses"], strict=True)))
        round_, games = self.history[-1]
        self.bodies.played(round_, actions_of(games), moves)
        log.warning("[run %s arena %d] resuming after round %d", self.run, self.arena, round_)
        with self._changed:
            self._round = round_
        self._reinforce(round_, games)
        return round_

    def _advance(self) -> list[tuple[int, int, int]]:
        """The round ends: every robot's moves."""
        moves = self.itinerary.advance()
        self.arrived = {robot for robot, _, to in moves if to == self.arena}
        return moves

    def play_round(self, round_: int) -> None:
        itinerary = self.itinerary
        held = itinerary.members(self.arena)
        games = itinerary.games()[self.arena]
        cues = [
            cue_of_game(self.decisions, round_, self.arena, g, self.game.n_cues)
            for g in range(len(games))
        ]
        turns = {}
        before = itinerary.last_game
        for (speaker, *hearers), cue in zip(games, cues, strict=True):
            turns[speaker] = self._turn(
                round_, speaker, cue=cue, hearers=tuple(hearers), previous=before[speaker]
            )
            for hearer in hearers:
                turns[hearer] = self._turn(round_, hearer, speaker=speaker, previous=before[hearer])
        with self._changed:
            self._round, self._turns, self._actions = round_, turns, {}
            self._awaited = set(turns)
        for robot, turn in turns.items():
            self._send(keys.member(self.run, robot, "turn"), turn)
        # While the robots decide: the bodies move as the round before said.
        self.bodies.move()
        stage = self.bodies.stage()
        waiting = self.action_timeout_secs
        if self.arrived & self._awaited:
            waiting *= ARRIVAL_WAIT_FACTOR
        if not self._wait(lambda: not self._awaited, waiting):
            self.counters["missing_action"] += len(self._awaited)
            log.warning(
                "[run %s arena %d round %d] no action from %s",
                self.run,
                self.arena,
                round_,
                sorted(self._awaited),
            )
        with self._changed:
            actions = dict(self._actions)
        said = {robot: (a.action, a.word) for robot, a in actions.items()}
        played = [
            judged(self.task, self.arena, game, cue, said)
            for game, cue in zip(games, cues, strict=True)
        ]
        moves = self._advance()
        self.bodies.played(round_, actions_of(played), moves)
        own_moves = [move for move in moves if move[1] == self.arena]
        self._log(round_, held, stage, played, own_moves)
        self._reinforce(round_, played, carry=round_ < self.settings.rounds)

    def _turn(self, round_: int, robot: int, **part: Any) -> PopulationTurn:
        carried = self._carried.pop(robot, None)
        if carried is not None:
            part["reinforced_round"], part["reinforcement_before"] = carried
        # Validated: pydantic's model_construct is Python, slower than validating (in Rust) a
        # message this small (10.6 against 4.5 us).
        return PopulationTurn(run=self.run, round=round_, arena=self.arena, robot=robot, **part)

    def _log(
        self,
        round_: int,
        held: list[int],
        stage: list[list[float]],
        games: list[GameRecord],
        moves: list[tuple[int, int, int]],
    ) -> None:
        """Logged before anyone is reinforced: a robot never learns from a round unlogged."""
        with self._changed:
            self.history.append((round_, games))
        if self.log_file is None and not self.observers:
            return
        text = round_line(round_, self.arena, held, games, moves, stage)
        if self.observers:
            watched = ArenaLog(run=self.run, arena=self.arena, lines=(text,))
            self._send(keys.arena(self.run, self.arena, "rounds"), watched)
        if self.log_file is not None:
            self.log_file.write(text + "\n")
            self.log_file.flush()

    def _reinforce(self, round_: int, games: list[GameRecord], *, carry: bool = False) -> None:
        """Each player's reinforcement: carried by its next turn when it plays here next
        round too (carry; the itinerary is at the next round), on its own otherwise. Two
        messages fewer a game, most rounds."""
        playing_next: set[int] = set()
        if carry:
            next_games = self.itinerary.games()[self.arena]
            playing_next = {robot for game in next_games for robot in game}
        for game in games:
            for robot in (game.speaker, *game.hearers):
                if robot in playing_next:
                    self._carried[robot] = (round_, game.reinforcement)
                    continue
                reinforcement = PopulationReinforcement(
                    run=self.run, round=round_, robot=robot, reinforcement=game.reinforcement
                )
                self._send(keys.member(self.run, robot, "reinforcement"), reinforcement)

    def collect_tables(self, timeout_secs: float) -> dict[int, PopulationTable]:
        """Arena 0, at the end: every robot's final tables, as many as came in time."""
        self._wait(lambda: len(self.tables) >= self.settings.robots, timeout_secs)
        with self._changed:
            return dict(self.tables)
