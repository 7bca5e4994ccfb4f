"""A population robot on the bus: whichever arena holds it sends it its part in a round; it
speaks (radios its word to the hearers, tells the arena what it did) or hears (acts on the
speaker's word), and learns from its game's reinforcement before it plays again.

Its turns for later rounds may come (from another arena, after a migration) before the
reinforcement of its last game: it keeps them until it has learned, so it learns and decides
in the order of the in-process engine.
"""

from __future__ import annotations

import logging
import threading

from agents.population import PopulationBrain
from agents.randomness import DecisionSource
from bus import keys
from bus.port import BusPort, Sender
from schemas.population import PopulationSettings
from schemas.population_messages import (
    PopulationAction,
    PopulationEnd,
    PopulationRadio,
    PopulationReinforcement,
    PopulationTable,
    PopulationTurn,
)

log = logging.getLogger("talkbots.population")


class PopulationRobotNode:
    def __init__(
        self, bus: BusPort, settings: PopulationSettings, *, run: str, index: int, instance: str
    ) -> None:
        self.bus, self.settings, self.run, self.index = bus, settings, run, index
        self.instance = instance
        self.brain = PopulationBrain(settings.game, DecisionSource(settings.seed), index=index)
        self.turns: dict[int, PopulationTurn] = {}
        self.words: dict[int, int] = {}
        #: The game played and not yet reinforced: (round, speaker?, row or cue, choice).
        self.awaiting: tuple[int, bool, int, int] | None = None
        self.ended: set[int] = set()
        self.learned = 0
        self.stopped = threading.Event()
        self._lock = threading.Lock()
        self._senders: dict[str, Sender] = {}

    def connect(self) -> None:
        run, me = self.run, self.index
        self.bus.subscribe(keys.member(run, me, "turn"), PopulationTurn, self.on_turn)
        self.bus.subscribe(keys.member(run, me, "radio"), PopulationRadio, self.on_radio)
        self.bus.subscribe(
            keys.member(run, me, "reinforcement"), PopulationReinforcement, self.on_reinforcement
        )
        self.bus.subscribe(keys.arena(run, keys.ANY, "end"), PopulationEnd, self.on_end)
        self._table = self.bus.sender(keys.member(run, me, "table"))
        self.bus.declare_presence(keys.alive(run, f"r{me}"))

    def _send(self, key: str, message: object) -> None:
        sender = self._senders.get(key)
        if sender is None:
            sender = self._senders[key] = self.bus.sender(key)
        sender(message)  # type: ignore[arg-type]

    def on_turn(self, turn: PopulationTurn) -> None:
        with self._lock:
            if turn.run != self.run or turn.robot != self.index:
                return
            self.turns[turn.round] = turn
            self._pump()

    def on_radio(self, radio: PopulationRadio) -> None:
        with self._lock:
            if radio.run == self.run:
                self.words[radio.round] = radio.word
                self._pump()

    def on_reinforcement(self, message: PopulationReinforcement) -> None:
        with self._lock:
            awaiting = self.awaiting
            if awaiting is None or message.round != awaiting[0] or message.robot != self.index:
                return
            _, spoke, row, choice = awaiting
            if spoke:
                self.brain.learn_spoken(row, choice, message.reinforcement)
            else:
                self.brain.learn_heard(row, choice, message.reinforcement)
            self.awaiting = None
            self.learned += 1
            self._pump()

    def on_end(self, end: PopulationEnd) -> None:
        with self._lock:
            if end.run == self.run:
                self.ended.add(end.arena)
                self._pump()

    def _pump(self) -> None:
        """Play the earliest turn kept, once the last game is learned from (and, a hearer,
        once the word has come); stop when every arena has ended and nothing is left."""
        while self.awaiting is None and self.turns:
            round_ = min(self.turns)
            turn = self.turns[round_]
            if turn.cue is not None:
                self._speak(turn)
            elif round_ in self.words:
                self._hear(turn, self.words.pop(round_))
            else:
                return
            del self.turns[round_]
        if self.awaiting is None and len(self.ended) == self.settings.arenas:
            self._finish()

    def _speak(self, turn: PopulationTurn) -> None:
        assert turn.cue is not None
        action, word, choice = self.brain.speak(turn.round, turn.cue)
        for hearer in turn.hearers:
            radio = PopulationRadio(run=self.run, round=turn.round, speaker=self.index, word=word)
            self._send(keys.member(self.run, hearer, "radio"), radio)
        self._act(turn, action, word)
        self.awaiting = (turn.round, True, turn.cue, choice)

    def _hear(self, turn: PopulationTurn, word: int) -> None:
        row, action = self.brain.hear(turn.round, word)
        self._act(turn, action, None)
        self.awaiting = (turn.round, False, row, action)

    def _act(self, turn: PopulationTurn, action: int, word: int | None) -> None:
        message = PopulationAction(
            run=self.run,
            round=turn.round,
            arena=turn.arena,
            robot=self.index,
            action=action,
            word=word,
        )
        self._send(keys.arena(self.run, turn.arena, f"action/{self.index}"), message)

    def _finish(self) -> None:
        if self.stopped.is_set():
            return
        speaker, hearer = self.brain.speaker, self.brain.hearer
        self._table(
            PopulationTable(
                run=self.run,
                robot=self.index,
                instance=self.instance,
                speaker_successes=tuple(map(tuple, speaker.successes.tolist())),
                speaker_tries=tuple(map(tuple, speaker.tries.tolist())),
                hearer_successes=tuple(map(tuple, hearer.successes.tolist())),
                hearer_tries=tuple(map(tuple, hearer.tries.tolist())),
            )
        )
        log.info("[run %s robot r%d] played %d games; stopping", self.run, self.index, self.learned)
        self.stopped.set()
