"""A robot process's logic: learner, sensor and radio modules wired to bus messages.

The node imports no transport: it is driven through a BusPort, a zenoh session in a robot
process or the in-memory fake in tests. Messages are handled in iteration order whatever order
they arrive in: a decision for iteration t waits until the reinforcement of t-1 was learned, so
a distributed run makes exactly the choices of the in-process engine.
"""

from __future__ import annotations

import logging
import math
import os
import resource
import threading
import time
from collections import Counter
from collections.abc import MutableMapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from agents.brains import (
    LEADER_BRAINS,
    Follower,
    Leader,
    LeaderDecision,
    make_follower,
    make_leader,
)
from agents.checkpoint import CheckpointWriter, checkpoint_path, load_checkpoint
from agents.radio import RadioLink, hear, say
from agents.randomness import DecisionSource
from agents.sensing import light_context
from bus import keys
from bus.port import BusPort, Sender
from schemas.messages import (
    Action,
    Message,
    RadioFrame,
    RadioStats,
    Reinforcement,
    RunControl,
    SensorReading,
    Status,
    TableSnapshot,
    Turn,
)
from schemas.processes import RobotOptions, Role
from schemas.settings import GameSettings, robot_index

LEADER_ID = "leader"
WORLD_ID = "world"
#: Periodic table snapshots (for dashboards) go out every snapshot_every iterations, and at
#: least this long apart: a viewer needs a few a second, not one per 10 of 400 iterations/s.
SNAPSHOT_MIN_SECS = 0.2
#: A stopping robot waits this long for its last checkpoint to reach the disk.
CHECKPOINT_FLUSH_SECS = 2.0


class RobotLog(logging.LoggerAdapter[logging.Logger]):
    """Prefixes every line with the run, the robot and the iteration it is at."""

    def __init__(self, logger: logging.Logger, *, run: str, robot: str) -> None:
        super().__init__(logger, {})
        self.where = f"run {run} robot {robot}"
        self.iteration = 0

    def process(
        self, msg: Any, kwargs: MutableMapping[str, Any]
    ) -> tuple[Any, MutableMapping[str, Any]]:
        return f"[{self.where} it {self.iteration}] {msg}", kwargs


@dataclass
class SensorModule:
    """The readings the world reported for this robot, by iteration, until they are used."""

    readings: dict[int, SensorReading] = field(default_factory=dict)

    def on_reading(self, iteration: int, reading: SensorReading) -> None:
        self.readings[iteration] = reading

    def forget_through(self, iteration: int) -> None:
        self.readings = {i: r for i, r in self.readings.items() if i > iteration}


#: A decision waiting for its reinforcement: (iteration, table row, what was decided).
Awaiting = tuple[int, int, int | LeaderDecision]


@dataclass
class Pending:
    cue: dict[int, int] = field(default_factory=dict)
    transmission: dict[int, tuple[int, ...]] = field(default_factory=dict)


class RobotNode:
    def __init__(
        self,
        *,
        bus: BusPort,
        run: str,
        robot_id: str,
        role: Role,
        instance: str,
        snapshot_every: int = 10,
        checkpoint_dir: Path | None = None,
        checkpoint_every: int = 10,
        checkpoint_min_secs: float = 0.0,
    ) -> None:
        self.bus = bus
        self.run = run
        self.robot_id = robot_id
        self.role = role
        self.index = robot_index(robot_id)
        if (self.index == 0) != (role == "leader"):
            raise ValueError(f"robot id {robot_id!r} cannot have role {role}")
        self.instance = instance
        self.snapshot_every = snapshot_every
        #: Where this robot's tables are checkpointed, every checkpoint_every iterations, and
        #: taken up from when it is restarted.
        self.checkpoint = (
            None if checkpoint_dir is None else checkpoint_path(checkpoint_dir, robot_id)
        )
        self.checkpoint_every = checkpoint_every
        #: ... and at least this long apart: a fast troupe would otherwise spend more on its
        #: checkpoints than on learning (a tenth of a robot's CPU at 400 iterations/s).
        self.checkpoint_min_secs = checkpoint_min_secs
        self._checkpointed_at = -math.inf
        self._snapshot_at = -math.inf
        #: This process's CPU seconds when it said ready: what the run cost it is the rest.
        self._cpu_at_ready: float | None = None
        self._checkpoints = CheckpointWriter(where=f"run {run} robot {robot_id}")
        self.counters: Counter[str] = Counter()
        self.sensors = SensorModule()
        self.settings: GameSettings | None = None
        self.roster: dict[str, str] = {}
        self.present: dict[str, set[str]] = {}
        self.brain: Leader | Follower | None = None
        self.learned_through = 0
        self.pending = Pending()
        self.awaiting: Awaiting | None = None
        #: The last decision's messages (radio, action), to say again to a world that was
        #: restarted while waiting for them.
        self.sent: tuple[RadioFrame | None, Action] | None = None
        #: The iteration whose decision to say again when its inputs come again.
        self.repeat_for: int | None = None
        self.ready_sent = False
        self.stop_after: int | None = None
        self.turn_came_at: dict[int, float] = {}
        self.stop_requested_at: float | None = None
        #: Since when no world has been present (a crash, a restart, a partition), if it left.
        self.world_absent_since: float | None = None
        self.stopped = threading.Event()
        #: Set once the world says it holds this robot's final messages.
        self.acknowledged = threading.Event()
        self._finals: list[tuple[Sender, Message]] = []
        self._lock = threading.RLock()
        self.log = RobotLog(logging.getLogger("talkbots.robot"), run=run, robot=robot_id)
        self._send_action = bus.sender(keys.action(run, robot_id))
        # The air is simulated by the receivers and loses packets by the seed; the bus itself
        # must deliver every transmission, or runs would stop being reproducible.
        self._send_radio = bus.sender(keys.radio_tx(run, robot_id))
        self._send_table = bus.sender(keys.table(run, robot_id), lossy=True)
        self._send_final_table = bus.sender(keys.table(run, robot_id))
        self._send_radio_stats = bus.sender(keys.radio_stats(run, robot_id), lossy=True)
        self._send_final_radio_stats = bus.sender(keys.radio_stats(run, robot_id))
        self.link: RadioLink | None = None
        self._send_status = bus.sender(keys.status(run, robot_id))

    @classmethod
    def from_options(
        cls, bus: BusPort, options: RobotOptions, *, instance: str | None = None
    ) -> RobotNode:
        return cls(
            bus=bus,
            run=options.run,
            robot_id=options.robot_id,
            role=options.role,
            instance=instance or keys.new_instance(),
            snapshot_every=options.snapshot_every,
            checkpoint_dir=options.checkpoint_dir,
            checkpoint_every=options.checkpoint_every,
            checkpoint_min_secs=options.checkpoint_min_secs,
        )

    # -- wiring ---------------------------------------------------------------------------------
    def connect(self) -> None:
        """Subscribe to this robot's inputs, then announce presence (in that order, so that
        whoever sees the token can already reach the subscriptions)."""
        run = self.run
        self.bus.subscribe(keys.control(run), RunControl, self.on_control)
        self.bus.subscribe(keys.reinforcement(run), Reinforcement, self.on_reinforcement)
        self.bus.subscribe(keys.turn(run, self.robot_id), Turn, self.on_turn)
        if self.role == "follower":
            self.bus.subscribe(keys.radio_tx(run, LEADER_ID), RadioFrame, self.on_radio)
        self.bus.watch_presence(keys.alive(run, keys.ANY) + "/*", self.on_presence)
        self.bus.declare_presence(keys.alive(run, self.robot_id) + f"/{self.instance}")

    # -- inputs ---------------------------------------------------------------------------------
    def _foreign(self, message: Message) -> bool:
        if message.run != self.run:
            self.counters["wrong_run"] += 1
            self.log.warning("dropped a message for run %s", message.run)
            return True
        return False

    def on_presence(self, key: str, alive: bool) -> None:
        parts = key.split("/")
        robot_id, instance = parts[-2], parts[-1]
        with self._lock:
            instances = self.present.setdefault(robot_id, set())
            if alive:
                instances.add(instance)
                if robot_id == WORLD_ID and self.world_absent_since is not None:
                    self.log.info("the world is back")
                    self.world_absent_since = None
            else:
                instances.discard(instance)
                if robot_id == WORLD_ID and not instances and self.brain is not None:
                    self.log.warning("the world left; waiting for it to come back")
                    self.world_absent_since = time.monotonic()
            self._maybe_ready()

    def on_control(self, control: RunControl) -> None:
        if self._foreign(control):
            return
        with self._lock:
            if control.command == "start" and control.settings is not None:
                if self.brain is None:
                    self._start(control.settings, control.roster or {})
                    if control.playing is not None and self.brain is not None:
                        self._take_up(control.playing)
                        self._pump()
                elif control.roster:
                    self.roster = dict(control.roster)  # a robot came back as a new instance
                    if control.playing is not None:
                        # The world re-admits this robot (it was seen gone): what it missed
                        # meanwhile is gone; say ready again, so the world knows this robot
                        # hears it before it plays on.
                        self._take_up(control.playing)
                        self.ready_sent = False
                        self._pump()
                self._maybe_ready()
            elif control.command == "stop":
                self.stop_after = control.last_iteration or 0
                if self.stop_requested_at is None:  # the world repeats its stop
                    self.stop_requested_at = time.monotonic()
                if self.learned_through >= self.stop_after:
                    self._stop()
                if self.robot_id in control.acknowledged:
                    self.acknowledged.set()

    def _start(self, settings: GameSettings, roster: dict[str, str]) -> None:
        if self.index >= settings.robots:
            self.log.error(
                "this run has %d robots; %s is not one of them", settings.robots, self.robot_id
            )
            self.counters["not_in_roster"] += 1
            return
        self.settings = settings
        self.roster = roster
        decisions = DecisionSource(settings.seed)
        if self.role == "leader":
            self.brain = make_leader(settings, decisions)
        else:
            self.brain = make_follower(settings, decisions, index=self.index)
            faults = settings.radio.faults(LEADER_ID, self.robot_id)
            self.link = RadioLink(faults, decisions, 0, self.index)
        self.log.info(
            "started: %d robots, %d words, learner %s",
            settings.robots,
            settings.n_words,
            settings.learner.name,
        )
        self._restore()

    def _restore(self) -> None:
        """Take up this robot's tables and counters from its checkpoint, if it has one."""
        saved = None if self.checkpoint is None else load_checkpoint(self.checkpoint)
        if saved is None or self.brain is None:
            return
        tables = self.brain.tables
        if len(saved.states) != len(tables) or any(
            s.successes.shape != t.successes.shape
            for s, t in zip(saved.states, tables, strict=False)
        ):
            self.counters["checkpoint_mismatch"] += 1
            self.log.error("checkpoint %s does not fit this game; starting afresh", self.checkpoint)
            return
        for table, state in zip(tables, saved.states, strict=True):
            table.state = state
        counters = dict(saved.counters)
        if self.link is not None:
            self.link.in_burst = bool(counters.pop("link_in_burst", 0))
            for name in vars(self.link.stats):
                setattr(self.link.stats, name, counters.pop(f"link_{name}", 0))
        self.counters.update(counters)
        self.counters["restored"] += 1
        self.learned_through = saved.learned_through
        self.log.iteration = saved.learned_through
        self.log.warning("took up my checkpoint of iteration %d", saved.learned_through)

    def _take_up(self, playing: int) -> None:
        """A robot (re)joins a run in progress: iteration `playing` is under way (its inputs
        are gone), so the next decision is for the iteration after it at the latest. A
        decision already made for `playing` is said again when that iteration's inputs come
        again: a restarted world never got it."""
        if self.awaiting is not None and self.awaiting[0] == playing:
            self.repeat_for = playing
        if playing - 1 > self.learned_through:
            self.counters["missed_iterations"] += playing - 1 - self.learned_through
            self.log.warning(
                "missed iterations %d-%d while away", self.learned_through + 1, playing - 1
            )
            self.learned_through = playing - 1
            self.log.iteration = self.learned_through
            if self.awaiting is not None and self.awaiting[0] <= self.learned_through:
                self.awaiting = None  # its reinforcement was lost with the link
            self._forget_through(playing - 1)

    def _forget_through(self, iteration: int) -> None:
        """Drop the inputs held for iterations up to this one: they are over."""
        self.pending.cue = {i: c for i, c in self.pending.cue.items() if i > iteration}
        self.pending.transmission = {
            i: t for i, t in self.pending.transmission.items() if i > iteration
        }
        self.turn_came_at = {i: t for i, t in self.turn_came_at.items() if i > iteration}
        self.sensors.forget_through(iteration)

    def _save_checkpoint(self) -> None:
        if self.checkpoint is None or self.brain is None:
            return
        counters = dict(self.counters)
        if self.link is not None:
            counters["link_in_burst"] = int(self.link.in_burst)
            counters.update({f"link_{k}": v for k, v in self.link.stats.as_dict().items()})
        self._checkpoints.submit(
            self.checkpoint,
            learned_through=self.learned_through,
            states=tuple(t.state for t in self.brain.tables),
            counters=counters,
        )

    def flush_checkpoints(self, timeout_secs: float = CHECKPOINT_FLUSH_SECS) -> bool:
        """Wait until the checkpoints submitted so far are on disk."""
        return self._checkpoints.flush(timeout_secs)

    def _maybe_ready(self) -> None:
        if self.ready_sent or self.settings is None or self.brain is None:
            return
        expected = set(self.roster) | {WORLD_ID}
        if all(self.present.get(robot_id) for robot_id in expected):
            self.ready_sent = True
            self._cpu_at_ready = time.process_time()
            self._send_status(self._status("ready"))

    def _stale(self, iteration: int) -> bool:
        """An input for an iteration already learned from is dropped (and counted)."""
        if iteration <= self.learned_through:
            self.counters["stale"] += 1
            return True
        return False

    def on_turn(self, turn: Turn) -> None:
        """Iteration t begins: learn from t-1's reinforcement if the turn carries it, then
        take t's readings (and, the leader, its cue) and decide when everything is in."""
        if self._foreign(turn):
            return
        with self._lock:
            iteration = turn.iteration
            before = turn.reinforcement_before
            # A turn sent again (to a robot that came back) carries a reinforcement the others
            # have learned from already: not stale news, only the turn itself is.
            if before is not None and iteration - 1 > self.learned_through:
                self._take_reinforcement(iteration - 1, before)
                if self.stopped.is_set():
                    return
            self._repeat_decision(iteration)
            if self._stale(iteration):
                return
            if self.role == "leader":
                n_cues = None if self.settings is None else self.settings.n_cues
                if turn.cue is None or (n_cues is not None and turn.cue >= n_cues):
                    self.counters["invalid_cue"] += 1
                    self.log.warning("dropped a turn with cue %s (%s cues)", turn.cue, n_cues)
                    return
                self.pending.cue[iteration] = turn.cue
            else:
                self.turn_came_at.setdefault(iteration, time.monotonic())
            self.sensors.on_reading(iteration, turn.sensors)
            self._pump()

    def on_radio(self, radio: RadioFrame) -> None:
        if self._foreign(radio):
            return
        with self._lock:
            leader_instance = self.roster.get(LEADER_ID)
            if leader_instance is not None and radio.instance != leader_instance:
                self.counters["radio_from_impostor"] += 1
                self.log.warning("ignored radio from %s instance %s", radio.sender, radio.instance)
                return
            if self.settings is None:
                self.counters["before_start"] += 1
                return
            if self._stale(radio.iteration):
                return
            if radio.iteration in self.pending.transmission:
                self.counters["duplicate_transmission"] += 1
                return
            self.pending.transmission[radio.iteration] = radio.packets
            self._pump()

    def _repeat_decision(self, iteration: int) -> None:
        if self.repeat_for != iteration or self.sent is None:
            return
        self.repeat_for = None
        radio, action = self.sent
        if action.iteration != iteration:
            return
        if radio is not None:
            self._send_radio(radio)
        self._send_action(action)
        self.counters["decisions_repeated"] += 1

    def expire_silent_transmissions(self, *, timeout_secs: float) -> None:
        """A follower whose iteration started timeout_secs ago without a transmission acts on
        silence: the bus lost the transmission (the simulated air never does this), which is
        counted apart, and the run goes on instead of hanging. With no leader present at all
        it acts on silence at once."""
        with self._lock:
            now = time.monotonic()
            leader_away = self.brain is not None and not self.present.get(LEADER_ID)
            for iteration, started in sorted(self.turn_came_at.items()):
                overdue = leader_away or now - started > timeout_secs
                unheard = iteration not in self.pending.transmission
                if overdue and unheard and iteration > self.learned_through:
                    self.counters["transmissions_missing"] += 1
                    self.log.warning("no transmission for iteration %d", iteration)
                    self.pending.transmission[iteration] = ()
            self._pump()

    def on_reinforcement(self, message: Reinforcement) -> None:
        if self._foreign(message):
            return
        with self._lock:
            if self._take_reinforcement(message.iteration, message.reinforcement):
                self._pump()

    def _take_reinforcement(self, iteration: int, reinforcement: int) -> bool:
        """Learn from an iteration's reinforcement (under the lock); False once the robot
        stopped on it (it was the last), or when it could not be taken."""
        if self.brain is None:
            # Not started yet (a restarted robot before the world's start): the start says
            # where the run is.
            self.counters["before_start"] += 1
            return False
        if self._stale(iteration):
            return False
        if iteration != self.learned_through + 1:
            self.log.warning(
                "reinforcement of %d before %d; catching up", iteration, self.learned_through + 1
            )
        if self.awaiting is not None and self.awaiting[0] == iteration:
            self._learn(self.awaiting, reinforcement)
        else:
            self.counters["missed_iterations"] += 1
            self.log.warning("no decision of mine for iteration %d", iteration)
        self.awaiting = None
        self.learned_through = iteration
        self.log.iteration = iteration
        self._forget_through(iteration)
        if self.checkpoint is not None and iteration % self.checkpoint_every == 0:
            now = time.monotonic()
            if now - self._checkpointed_at >= self.checkpoint_min_secs:
                self._checkpointed_at = now
                self._save_checkpoint()
        if self.snapshot_every and iteration % self.snapshot_every == 0:
            now = time.monotonic()
            if now - self._snapshot_at >= SNAPSHOT_MIN_SECS:
                self._snapshot_at = now
                self._send_table(self.snapshot(final=False))
                if self.link is not None:
                    self._send_radio_stats(self.radio_stats(final=False))
        if self.stop_after is not None and iteration >= self.stop_after:
            self._stop()
            return False
        return True

    # -- decisions ------------------------------------------------------------------------------
    def _pump(self) -> None:
        next_iteration = self.learned_through + 1
        if self.awaiting is not None or self.brain is None or self.settings is None:
            return
        if isinstance(self.brain, LEADER_BRAINS):
            if next_iteration not in self.pending.cue:
                return
            cue = self.pending.cue.pop(next_iteration)
            decision = self.brain.decide(next_iteration, cue)
            self.awaiting = (next_iteration, cue, decision)
            radio = RadioFrame(
                run=self.run,
                iteration=next_iteration,
                sender=self.robot_id,
                instance=self.instance,
                packets=say(self.settings, decision.word),
            )
            action_message = Action(
                run=self.run,
                iteration=next_iteration,
                robot=self.robot_id,
                instance=self.instance,
                action=decision.action,
                word=decision.word,
            )
            self.sent = (radio, action_message)
            self._send_radio(radio)
            self._send_action(action_message)
        else:
            if next_iteration not in self.pending.transmission or self.link is None:
                return
            contexts = self.settings.contexts
            reading = self.sensors.readings.get(next_iteration)
            if contexts > 1 and reading is None:
                return  # the context comes from this iteration's readings
            context = light_context(reading.light_level, contexts=contexts) if reading else 0
            packets = self.pending.transmission.pop(next_iteration)
            words = hear(self.link, self.settings, packets, iteration=next_iteration)
            row = self.brain.row(words, context)
            action = self.brain.decide(next_iteration, row)
            self.awaiting = (next_iteration, row, action)
            follower_action = Action(
                run=self.run,
                iteration=next_iteration,
                robot=self.robot_id,
                instance=self.instance,
                action=action,
                heard=self.settings.utterance(words),
            )
            self.sent = (None, follower_action)
            self._send_action(follower_action)
        self.counters["decisions"] += 1

    def _learn(self, awaiting: Awaiting, reinforcement: int) -> None:
        _, row, decided = awaiting
        brain = self.brain
        if isinstance(brain, LEADER_BRAINS):
            assert isinstance(decided, LeaderDecision)
            brain.learn(row, decided, reinforcement)
        elif brain is not None:
            assert isinstance(decided, int)
            brain.learn(row, decided, reinforcement)
        self.counters["updates"] += 1

    # -- outputs --------------------------------------------------------------------------------
    def snapshot(self, *, final: bool) -> TableSnapshot:
        assert self.brain is not None
        tables = self.brain.tables
        word_map = self.brain.word_map if isinstance(self.brain, LEADER_BRAINS) else None
        return TableSnapshot(
            run=self.run,
            iteration=self.learned_through,
            robot=self.robot_id,
            role=self.role,
            successes=tuple(tuple(row) for t in tables for row in t.successes.tolist()),
            tries=tuple(tuple(row) for t in tables for row in t.tries.tolist()),
            word_map=word_map,
            parts=tuple(t.state.rows for t in tables) if len(tables) > 1 else (),
            final=final,
        )

    def radio_stats(self, *, final: bool) -> RadioStats:
        assert self.link is not None
        fields = {
            "run": self.run,
            "iteration": self.learned_through,
            "robot": self.robot_id,
            "sender": LEADER_ID,
            "final": final,
            **self.link.stats.as_dict(),
        }
        return RadioStats.model_validate(fields)

    def _status(self, state: Literal["ready", "stopping"]) -> Status:
        return Status(
            run=self.run,
            robot=self.robot_id,
            instance=self.instance,
            role=self.role,
            pid=os.getpid(),
            state=state,
            counters=dict(self.counters),
        )

    def world_gone(self, *, grace_secs: float) -> bool:
        """The world left more than grace_secs ago and has not come back."""
        since = self.world_absent_since
        return since is not None and time.monotonic() - since > grace_secs

    def stop_overdue(self, *, grace_secs: float) -> bool:
        """A stop was asked for, but the last reinforcement has not come within grace_secs."""
        asked = self.stop_requested_at
        return asked is not None and time.monotonic() - asked > grace_secs

    def force_stop(self, reason: str | None = None) -> None:
        with self._lock:
            if reason is None:
                self.log.warning("stopping without the reinforcement of %s", self.stop_after)
            else:
                self.log.warning("stopping: %s", reason)
            self._stop()

    def resend_finals(self) -> None:
        """Say the final messages again: the world has not acknowledged them."""
        with self._lock:
            self.log.info("no acknowledgement of my final messages yet; saying them again")
            for send, message in self._finals:
                send(message)

    def world_present(self) -> bool:
        with self._lock:
            return bool(self.present.get(WORLD_ID))

    def _stop(self) -> None:
        if self.stopped.is_set():
            return
        if self.brain is not None:
            self._finals.append((self._send_final_table, self.snapshot(final=True)))
        if self.link is not None:
            self._finals.append((self._send_final_radio_stats, self.radio_stats(final=True)))
        if not self.flush_checkpoints():
            self.log.warning("the last checkpoint was not on disk in %.0f s", CHECKPOINT_FLUSH_SECS)
        if self._checkpoints.failed:
            self.counters["checkpoint_failures"] = self._checkpoints.failed
        rejected = sum(self.bus.counters.rejected.values())
        self.counters["rejected_payloads"] = rejected
        self.counters["peak_rss_kib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        if self._cpu_at_ready is not None:
            self.counters["cpu_ms_in_run"] = round(
                1000 * (time.process_time() - self._cpu_at_ready)
            )
        self._finals.append((self._send_status, self._status("stopping")))
        for send, message in self._finals:
            send(message)
        self.log.info("stopping after iteration %d", self.learned_through)
        self.stopped.set()
