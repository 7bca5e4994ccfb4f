"""A robot process's protocol core: its brain, sensor and radio modules wired to bus messages.

The node imports no transport: it is driven through a BusPort, a zenoh session in a robot
process or the in-memory fake in tests, and it reads time only from the clock it is given.
Messages are handled in iteration order whatever order they arrive in: a decision for t
waits until the reinforcement of t-1 was learned, so a distributed run makes exactly the
in-process engine's choices. Its parts: who it sees (presence.py), what it was told
(inputs.py), its step (step.py), what it reports (telemetry.py), its checkpoints.
"""

from __future__ import annotations

import logging
import threading
from collections import Counter

from agents.brains import Follower, Leader, LeaderDecision
from agents.clock import WALL_CLOCK, Clock
from agents.inputs import Inputs
from agents.keeping import RobotCheckpoints
from agents.logs import IterationLog
from agents.presence import Presence
from agents.radio import RadioLink
from agents.randomness import DecisionSource
from agents.telemetry import Reporter
from agents.throttle import Throttle
from bus import keys
from bus.port import BusPort
from schemas.messages import (
    Action,
    Message,
    RadioFrame,
    Reinforcement,
    RunControl,
    Turn,
)
from schemas.processes import RobotOptions
from schemas.settings import GameSettings

#: Periodic table snapshots (for dashboards) go out every snapshot_every iterations, at least
#: this long apart: a person reads a table a second (five were 2/5 of the dashboard's CPU).
SNAPSHOT_MIN_SECS = 1.0
#: A decision waiting for its reinforcement: (iteration, table row, what was decided).
Awaiting = tuple[int, int, int | LeaderDecision]


class RobotNode:
    def __init__(
        self,
        bus: BusPort,
        options: RobotOptions,
        *,
        instance: str | None = None,
        clock: Clock = WALL_CLOCK,
    ) -> None:
        self.bus = bus
        self.options = options
        self.run, self.robot_id, self.role = options.run, options.robot_id, options.role
        self.index = options.index or 0  # by its id; its place in the roster once started
        self.instance = instance or keys.new_instance()
        self.clock = clock
        logger = logging.getLogger("talkbots.robot")
        self.log = IterationLog(logger, run=self.run, who=f"robot {self.robot_id}")
        self.counters: Counter[str] = Counter()
        self.presence = Presence(clock)
        self.inputs = Inputs()
        run, robot_id = self.run, self.robot_id
        self.checkpoints = RobotCheckpoints(
            options.checkpoint_dir,
            robot_id,
            every=options.checkpoint_every,
            min_secs=options.checkpoint_min_secs,
            clock=clock,
            where=f"run {run} robot {robot_id}",
        )
        self.reporter = Reporter(
            bus,
            run=run,
            robot_id=robot_id,
            role=self.role,
            instance=self.instance,
            counters=self.counters,
            snapshots=Throttle(options.snapshot_every, SNAPSHOT_MIN_SECS, clock),
            checkpoints=self.checkpoints,
            log=self.log,
        )
        self.settings: GameSettings | None = None
        self.brain: Leader | Follower | None = None
        self.link: RadioLink | None = None
        self.learned_through = 0
        self.awaiting: Awaiting | None = None
        #: The last decision's messages (radio, action), to say again to a world that was
        #: restarted while waiting for them; and the iteration whose decision to say again
        #: when its inputs come again.
        self.sent: tuple[RadioFrame | None, Action] | None = None
        self.repeat_for: int | None = None
        self.ready_sent = False
        self.stop_after: int | None = None
        self.stop_requested_at: float | None = None
        self.stopped = threading.Event()
        #: Set once the world says it holds this robot's final messages.
        self.acknowledged = threading.Event()
        #: Set when, after this instance played, the world's roster names another for its id.
        self.superseded = threading.Event()
        self._lock = threading.RLock()
        self._send_action = bus.sender(keys.action(run, robot_id))
        # The air is simulated by the receivers and loses packets by the seed; the bus itself
        # must deliver every transmission, or runs would stop being reproducible.
        self._send_radio = bus.sender(keys.radio_tx(run, robot_id))

    def connect(self) -> None:
        """Subscribe to this robot's inputs, then announce presence (in that order, so that
        whoever sees the token can already reach the subscriptions)."""
        run = self.run
        self.bus.subscribe(keys.control(run), RunControl, self.on_control)
        self.bus.subscribe(keys.reinforcement(run), Reinforcement, self.on_reinforcement)
        self.bus.subscribe(keys.turn(run, self.robot_id), Turn, self.on_turn)
        self._subscribe_role_inputs()
        self.bus.watch_presence(keys.alive(run, keys.ANY) + "/*", self.on_presence)
        self.bus.declare_presence(keys.alive(run, self.robot_id) + f"/{self.instance}")

    # -- membership -----------------------------------------------------------------------------
    def _foreign(self, message: Message) -> bool:
        if message.run != self.run:
            self.counters["wrong_run"] += 1
            self.log.warning("dropped a message for run %s", message.run)
            return True
        return False

    def on_presence(self, key: str, alive: bool) -> None:
        robot_id, instance = key.split("/")[-2:]
        with self._lock:
            change = self.presence.seen(robot_id, instance, alive, playing=self.brain is not None)
            if change == "back":
                self.log.info("the world is back")
            elif change == "left":
                self.log.warning("the world left; waiting for it to come back")
            self._maybe_ready()

    def on_control(self, control: RunControl) -> None:
        if self._foreign(control):
            return
        with self._lock:
            if control.command == "start" and control.settings is not None:
                self._on_start(control)
            elif control.command == "stop":
                self.stop_after = control.last_iteration or 0
                if self.stop_requested_at is None:  # the world repeats its stop
                    self.stop_requested_at = self.clock.now()
                if self.learned_through >= self.stop_after:
                    self._stop()
                if self.robot_id in control.acknowledged and self._accepted(None):
                    self.acknowledged.set()

    def _on_start(self, control: RunControl) -> None:
        assert control.settings is not None
        if not self._accepted(control.roster):
            return
        if self.brain is None:
            self._start(control.settings, control.roster or {})
            if control.playing is not None and self.brain is not None:
                self._take_up(control.playing)
                self._pump()
        elif control.roster:
            self.presence.roster = dict(control.roster)  # a robot came back as a new instance
            if control.playing is not None:
                # The world re-admits this robot (it was seen gone): what it missed meanwhile
                # is gone; say ready again, so the world knows it hears it before it plays on.
                self._take_up(control.playing)
                self.ready_sent = False
                self._pump()
        self._maybe_ready()

    def _accepted(self, roster: dict[str, str] | None) -> bool:
        """Whether the world plays this id as this instance; if not, a duplicate waits (the
        other may be dead, its token not yet expired) and one that played leaves."""
        other = self.presence.other_instance(self.robot_id, self.instance, roster)
        if other is None:
            return True
        self.presence.roster = dict(roster or self.presence.roster)
        if self.brain is not None:
            self.log.error("the world now plays %s as instance %s; leaving", self.robot_id, other)
            self.superseded.set()
            return False
        if not self.counters["not_accepted"]:
            self.log.warning("the world plays %s as instance %s; waiting", self.robot_id, other)
        self.counters["not_accepted"] += 1
        return False

    def _start(self, settings: GameSettings, roster: dict[str, str]) -> None:
        ids = settings.robot_ids
        if self.robot_id not in ids or (ids.index(self.robot_id) == 0) != (self.role == "leader"):
            self.log.error("%s as a %s is not in this run: %s", self.robot_id, self.role, ids)
            self.counters["not_in_roster"] += 1
            return
        self.index = ids.index(self.robot_id)
        self.reporter.sender = settings.leader_id
        self.settings = settings
        self.presence.roster = roster
        self._make_brain(settings, DecisionSource(settings.seed))
        name, words = settings.learner.name, settings.n_words
        self.log.info("started: %d robots, %d words, learner %s", settings.robots, words, name)
        self._restore()

    def _restore(self) -> None:
        """Take up this robot's tables and counters from its checkpoint, if it has one."""
        assert self.brain is not None
        try:
            taken = self.checkpoints.take_up(self.brain, self.link, self.counters)
        except ValueError as error:
            self.counters["checkpoint_mismatch"] += 1
            self.log.error("%s; starting afresh", error)
            return
        if taken is not None:
            self.counters["restored"] += 1
            self.learned_through = self.log.iteration = taken
            self.log.warning("took up my checkpoint of iteration %d", taken)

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
            self.learned_through = self.log.iteration = playing - 1
            if self.awaiting is not None and self.awaiting[0] <= self.learned_through:
                self.awaiting = None  # its reinforcement was lost with the link
            self.inputs.forget_through(playing - 1)

    def _maybe_ready(self) -> None:
        if self.ready_sent or self.settings is None or self.brain is None:
            return
        if self.presence.everyone():
            self.ready_sent = True
            self.reporter.ready()

    # -- inputs ---------------------------------------------------------------------------------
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
            iteration, before = turn.iteration, turn.reinforcement_before
            # A turn sent again (to a robot that came back) carries a reinforcement the others
            # have learned from already: not stale news, only the turn itself is.
            if before is not None and iteration - 1 > self.learned_through:
                self._take_reinforcement(iteration - 1, before)
                if self.stopped.is_set():
                    return
            self._repeat_decision(iteration)
            if self._stale(iteration):
                return
            if not self._take_turn(turn):
                return
            if turn.sensors is not None:
                self.inputs.readings[iteration] = turn.sensors
            self._pump()

    def _learns_in_order(self, turn: Turn) -> bool:
        """Whether the turn brings the awaited reinforcement and no stop, repeat or readings."""
        awaiting = self.awaiting
        return (
            turn.reinforcement_before is not None
            and awaiting is not None
            and awaiting[0] == turn.iteration - 1 == self.learned_through + 1
            and self.repeat_for is None
            and self.stop_after is None
            and not self.stopped.is_set()
            and turn.sensors is None
        )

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
            expected = self.learned_through + 1
            self.log.warning("reinforcement of %d before %d; catching up", iteration, expected)
        if self.awaiting is not None and self.awaiting[0] == iteration:
            self._learn(self.awaiting, reinforcement)
        else:
            self.counters["missed_iterations"] += 1
            self.log.warning("no decision of mine for iteration %d", iteration)
        return self._learned(iteration)

    def _learned(self, iteration: int) -> bool:
        """The iteration is over for this robot: report, checkpoint, stop if it was the last."""
        self.awaiting = None
        self.learned_through = self.log.iteration = iteration
        self.inputs.forget_through(iteration)
        assert self.brain is not None
        self.reporter.learned(iteration, self.brain, self.link)
        if self.stop_after is not None and iteration >= self.stop_after:
            self._stop()
            return False
        return True

    # -- decisions ------------------------------------------------------------------------------
    def _pump(self) -> None:
        """Decide for the next iteration once its inputs are in and the last was learned."""
        if self.awaiting is None and self.brain is not None and self.settings is not None:
            self._decide(self.settings, self.learned_through + 1)

    # -- what a role does its own way (agents/roles.py) ---------------------------------------
    def _subscribe_role_inputs(self) -> None:
        """Subscribe to what only this role hears."""

    def _make_brain(self, settings: GameSettings, decisions: DecisionSource) -> None:
        raise NotImplementedError

    def _take_turn(self, turn: Turn) -> bool:
        """Take what this role uses of its turn; False if the turn is dropped."""
        raise NotImplementedError

    def _decide(self, settings: GameSettings, iteration: int) -> None:
        """Decide for the iteration if its inputs are in (brain started, nothing awaited)."""
        raise NotImplementedError

    def _learn(self, awaiting: Awaiting, reinforcement: int) -> None:
        _, row, decided = awaiting
        self._brain_learns(row, decided, reinforcement)
        self.counters["updates"] += 1
        self.reporter.stepped(self.settings, awaiting, reinforcement)

    def _brain_learns(self, row: int, decided: int | LeaderDecision, reinforcement: int) -> None:
        raise NotImplementedError

    # -- stopping -------------------------------------------------------------------------------
    def world_gone(self, *, grace_secs: float) -> bool:
        return self.presence.world_gone(grace_secs=grace_secs)

    def world_present(self) -> bool:
        with self._lock:
            return self.presence.world_present()

    def stop_overdue(self, *, grace_secs: float) -> bool:
        """A stop was asked for, but the last reinforcement has not come within grace_secs."""
        asked = self.stop_requested_at
        return asked is not None and self.clock.now() - asked > grace_secs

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
            self.reporter.resend_finals()

    def _stop(self) -> None:
        if self.stopped.is_set():
            return
        self.reporter.stop(self.brain, self.link, self.learned_through)
        self.log.info("stopping after iteration %d", self.learned_through)
        self.stopped.set()
