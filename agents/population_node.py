"""A population robot on the bus: whichever arena holds it sends it its part in a round; it
speaks (radios its word to the hearers, tells the arena what it did) or hears (acts on the
speaker's word), and learns from its game's reinforcement before it plays again.

Its turns for later rounds may come (from another arena, after a migration) before the
reinforcement of its last game, or even before the turn of that game (the arenas go at their
own pace): it keeps them until it has learned from the game each names as the one before, so it
learns and decides in the order of the in-process engine.

Before its first game it asks every arena for the games it played since its checkpoint (none,
on a first start): a robot restarted after a kill learns them again, so its tables are those
it would have had. A turn for the game it awaits the reinforcement of (its arena restarted)
is answered with the same action again.
"""

from __future__ import annotations

import logging
import threading

from agents.clock import WALL_CLOCK, Clock
from agents.keeping import RobotCheckpoints
from agents.population import PopulationBrain
from agents.randomness import DecisionSource
from bus import keys
from bus.port import BusPort, Sender
from schemas.messages import Message
from schemas.population import GameRecord, PopulationSettings
from schemas.population_messages import (
    PopulationAction,
    PopulationEnd,
    PopulationHistory,
    PopulationRadio,
    PopulationRecover,
    PopulationReinforcement,
    PopulationTable,
    PopulationTurn,
)

log = logging.getLogger("talkbots.population")


class PopulationRobotNode:
    def __init__(
        self,
        bus: BusPort,
        settings: PopulationSettings,
        *,
        run: str,
        index: int,
        instance: str,
        checkpoints: RobotCheckpoints | None = None,
        clock: Clock = WALL_CLOCK,
    ) -> None:
        self.bus, self.settings, self.run, self.index = bus, settings, run, index
        self.instance = instance
        self.brain = PopulationBrain(settings.game, DecisionSource(settings.seed), index=index)
        self.turns: dict[int, PopulationTurn] = {}
        #: Words heard, by round and speaker: a hearer takes only its speaker's.
        self.words: dict[int, dict[int, int]] = {}
        #: The game played and not yet reinforced: (round, speaker?, row or cue, choice).
        self.awaiting: tuple[int, bool, int, int] | None = None
        self.ended: set[int] = set()
        self.learned = 0
        #: The last round it learned from (or found it has nothing to learn from); until
        #: `recovered`, its games since are asked for.
        self.learned_round = 0
        self.recovered = False
        self.histories: dict[int, PopulationHistory] = {}
        self.asked_before: int | None = None
        self.sent: list[tuple[str, Message]] = []
        self.checkpoints = checkpoints
        self.clock = clock
        if checkpoints is not None:
            saved = checkpoints.take_up_tables(self.brain)
            if saved is not None:
                self.learned_round = saved
        self.stopped = threading.Event()
        # Re-entrant: on the in-memory bus an answer arrives inside the call that asked.
        self._lock = threading.RLock()
        self._senders: dict[str, Sender] = {}

    def connect(self) -> None:
        run, me = self.run, self.index
        self.bus.subscribe(keys.member(run, me, "turn"), PopulationTurn, self.on_turn)
        self.bus.subscribe(keys.member(run, me, "radio"), PopulationRadio, self.on_radio)
        self.bus.subscribe(
            keys.member(run, me, "reinforcement"), PopulationReinforcement, self.on_reinforcement
        )
        self.bus.subscribe(keys.arena(run, keys.ANY, "end"), PopulationEnd, self.on_end)
        self.bus.subscribe(keys.member(run, me, "history"), PopulationHistory, self.on_history)
        self._recover = self.bus.sender(keys.member(run, me, "recover"))
        self._table = self.bus.sender(keys.member(run, me, "table"))
        self.bus.declare_presence(keys.alive(run, f"r{me}"))

    def _send(self, key: str, message: Message) -> None:
        sender = self._senders.get(key)
        if sender is None:
            sender = self._senders[key] = self.bus.sender(key)
        sender(message)

    def on_turn(self, turn: PopulationTurn) -> None:
        with self._lock:
            if turn.run != self.run or turn.robot != self.index:
                return
            if turn.reinforced_round is not None and turn.reinforcement_before is not None:
                self._learn(turn.reinforced_round, turn.reinforcement_before)
            if self.awaiting is not None and turn.round == self.awaiting[0]:
                for key, message in self.sent:  # its arena asks again: the same answer
                    self._send(key, message)
                return
            if turn.round <= self.learned_round:
                return
            self.turns[turn.round] = turn
            if turn.word is not None and turn.speaker is not None:
                self.words.setdefault(turn.round, {}).setdefault(turn.speaker, turn.word)
            self._pump()

    def on_history(self, history: PopulationHistory) -> None:
        with self._lock:
            if history.run != self.run or history.before != self.asked_before:
                return
            self.histories[history.arena] = history
            if len(self.histories) < self.settings.arenas:
                return
            played = sorted((r, g) for h in self.histories.values() for r, g in h.games)
            for round_, game in played:
                self._learn_again(round_, game)
            self.recovered = True
            self._pump()

    def ask_again(self) -> None:
        """Ask once more for the games it missed (an arena may have been away), or, waiting
        with nothing to do, for a turn an arena may have sent while it was away."""
        with self._lock:
            if not self.recovered and self.asked_before is not None:
                self._ask(self.asked_before)
            elif self.awaiting is None and not self.stopped.is_set() and not self._playable():
                self.say_here()

    def say_here(self) -> None:
        self._recover(PopulationRecover(run=self.run, robot=self.index))

    def _ask(self, before: int) -> None:
        self.asked_before = before
        ask = PopulationRecover(
            run=self.run, robot=self.index, after=self.learned_round, before=before
        )
        self._recover(ask)

    def _learn_again(self, round_: int, game: GameRecord) -> None:
        """One of its past games, from an arena's log, learned as it was the first time."""
        if round_ <= self.learned_round:
            return
        self.learned_round = round_
        if game.word >= 0:  # a speaker that never spoke: nobody played
            self.brain.learn_from(game, self.index)
            self.learned += 1

    def on_radio(self, radio: PopulationRadio) -> None:
        with self._lock:
            if radio.run == self.run:
                self.words.setdefault(radio.round, {})[radio.speaker] = radio.word
                self._pump()

    def on_reinforcement(self, message: PopulationReinforcement) -> None:
        with self._lock:
            if message.robot == self.index and self._learn(message.round, message.reinforcement):
                self._pump()

    def _learn(self, round_: int, reinforcement: int) -> bool:
        """Learn from the awaited game's reinforcement; False if it is not the awaited one."""
        awaiting = self.awaiting
        if awaiting is None or round_ != awaiting[0]:
            return False
        _, spoke, row, choice = awaiting
        if spoke:
            self.brain.learn_spoken(row, choice, reinforcement)
        else:
            self.brain.learn_heard(row, choice, reinforcement)
        self.awaiting = None
        self.learned += 1
        self.learned_round = round_
        for stale in [r for r in self.words if r <= round_]:
            del self.words[stale]
        if self.checkpoints is not None:
            self.checkpoints.save_tables_if_due(round_, self.brain)
        return True

    def on_end(self, end: PopulationEnd) -> None:
        with self._lock:
            if end.run == self.run:
                self.ended.add(end.arena)
                self._pump()

    def _playable(self) -> bool:
        """Whether its earliest turn kept is one it may play: it has learned from the game
        before it (a hearer's may still wait for the word)."""
        return bool(self.turns) and self.turns[min(self.turns)].previous <= self.learned_round

    def _pump(self) -> None:
        """Play the earliest turn kept, once the game before it is learned from (and, a
        hearer, once the word has come); stop when every arena has ended and nothing is left."""
        if self.turns and not self.recovered:
            if self.asked_before is None:
                self._ask(min(self.turns))
            return
        while self.awaiting is None and self._playable():
            round_ = min(self.turns)
            turn = self.turns[round_]
            if turn.cue is not None:
                self._speak(turn)
            elif turn.speaker in self.words.get(round_, {}):
                self._hear(turn, self.words.pop(round_)[turn.speaker])
            else:
                return
            del self.turns[round_]
        if self.awaiting is None and len(self.ended) == self.settings.arenas:
            self._finish()

    def _speak(self, turn: PopulationTurn) -> None:
        assert turn.cue is not None
        action, word, choice = self.brain.speak(turn.round, turn.cue)
        self.sent = []
        radio = PopulationRadio(run=self.run, round=turn.round, speaker=self.index, word=word)
        for hearer in turn.hearers:
            key = keys.member(self.run, hearer, "radio")
            self.sent.append((key, radio))
            self._send(key, radio)
        self._act(turn, action, word)
        self.awaiting = (turn.round, True, turn.cue, choice)

    def _hear(self, turn: PopulationTurn, word: int) -> None:
        row, action = self.brain.hear(turn.round, word)
        self.sent = []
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
        key = keys.arena(self.run, turn.arena, f"action/{self.index}")
        self.sent.append((key, message))
        self._send(key, message)

    def _finish(self) -> None:
        if self.stopped.is_set():
            return
        if self.checkpoints is not None:
            self.checkpoints.save_tables_if_due(self.learned_round, self.brain, now=True)
            self.checkpoints.flush(5.0)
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
