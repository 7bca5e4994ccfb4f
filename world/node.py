"""The world process's protocol core: the iteration clock, the reinforcement and the run's log.

Like the robot node it is driven through a BusPort, and it reads time only from the clock it is
given. It waits for the whole troupe (world/membership.py), then for each iteration sends every
robot its turn (readings, the leader's cue, the reinforcement of the iteration before), waits
for every robot's action (a robot that is late counts as acting wrongly), moves the bodies (while
the robots decide the next iteration, where nothing they read or are judged by depends on the
bodies), and logs the iteration with where the bodies stood at its turns; its reinforcement
goes out with the next turn, or on its own when no turn follows at once (the end, a pause).
What it collects for the summary is world/finals.py's; what it shows dashboards,
world/feed.py's.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO, TypeVar

from agents.clock import WALL_CLOCK, Clock
from agents.logs import IterationLog
from bus import keys
from bus.port import BusPort
from schemas.messages import (
    Action,
    RadioStats,
    Reinforcement,
    RunControl,
    Status,
    TableSnapshot,
)
from schemas.names import WORLD_ID
from schemas.processes import WorldOptions
from schemas.runfiles import IterationRecord, LogEntry
from schemas.settings import GameSettings
from world.admission import Admission, Waits
from world.feed import DashboardFeed
from world.finals import Finals
from world.membership import Troupe
from world.model import WorldModel
from world.run_log import RunLog
from world.turns import Turns

#: What a robot reports of itself: its table or its radio counters.
M = TypeVar("M", TableSnapshot, RadioStats)


@dataclass
class WorldOutcome:
    records: list[IterationRecord]
    completed: bool
    reason: str
    wall_seconds: float
    #: Iterations played by this world process (the rest came from the log it resumed).
    played: int = 0


class WorldNode:
    def __init__(
        self,
        *,
        bus: BusPort,
        settings: GameSettings,
        run: str,
        instance: str,
        options: WorldOptions,
        log_file: IO[str] | None = None,
        final_wait_secs: float = 15.0,
        resumed: list[LogEntry] | None = None,
        clock: Clock = WALL_CLOCK,
    ) -> None:
        self.bus = bus
        self.settings = settings
        self.run = run
        self.instance = instance
        #: The world process's options: how long to wait for actions, while a robot is gone
        #: whether to pause (up to absent_timeout_secs) or go on, the pace, the dashboards.
        self.options = options
        self.run_log = None if log_file is None else RunLog(log_file)
        self.final_wait_secs = final_wait_secs
        self.clock = clock
        #: The log of the world process this one replaces: it plays on after its last entry.
        self.resumed = resumed or []
        self.log = IterationLog(logging.getLogger("talkbots.world"), run=run, who="world")
        self.troupe = Troupe(expected=settings.robot_ids)
        self.finals = Finals(self.troupe.expected)
        # The world process always moves the bodies: the log and the dashboard show them.
        # The bodies wait to be moved by an iteration's actions until the next turns are out,
        # where the game allows: the physics then runs while the robots decide (A/B in
        # docs/benchmarks.md).
        self.model = WorldModel(settings, self.troupe.expected, physics=True, defer_motion=True)
        self.counters: Counter[str] = Counter()
        #: Seconds each iteration took.
        self.latencies: list[float] = []
        #: CPU seconds this process spent playing (all its threads).
        self.cpu_seconds = 0.0
        self._actions: dict[str, Action] = {}
        #: (iteration, reinforcement, missing) concluded but not sent yet: the next turn
        #: carries it.
        self._held: tuple[int, int, tuple[str, ...]] | None = None
        self.waits = Waits(clock)
        self._changed, self._stop_requested = self.waits.changed, self.waits.stop
        self._paused = threading.Event()
        self._send_reinforcement = bus.sender(keys.reinforcement(run))
        self._send_control = bus.sender(keys.control(run))
        self.turns = Turns(bus, run=run, robot_ids=self.troupe.expected)
        state = bus.sender(keys.state(run), lossy=True)
        self.feed = DashboardFeed(
            state, run=run, scenario=settings.scenario, robot_ids=self.troupe.expected, clock=clock
        )
        self.admission = Admission(
            self.troupe,
            self.waits,
            options,
            self.log,
            send_start=self._send_start,
            resend_turns=self.turns.send_again,
        )

    @classmethod
    def from_options(
        cls,
        bus: BusPort,
        options: WorldOptions,
        settings: GameSettings,
        *,
        log_file: IO[str] | None = None,
        resumed: list[LogEntry] | None = None,
    ) -> WorldNode:
        return cls(
            bus=bus,
            settings=settings,
            run=options.run,
            instance=keys.new_instance(),
            options=options,
            log_file=log_file,
            resumed=resumed,
        )

    @property
    def iteration(self) -> int:
        return self.log.iteration

    def connect(self) -> None:
        run = self.run
        self.bus.subscribe(keys.action(run, keys.ANY), Action, self.on_action)
        self.bus.subscribe(keys.status(run, keys.ANY), Status, self.on_status)
        self.bus.subscribe(keys.table(run, keys.ANY), TableSnapshot, self.on_table)
        self.bus.subscribe(keys.radio_stats(run, keys.ANY), RadioStats, self.on_radio_stats)
        self.bus.subscribe(keys.control(run), RunControl, self.on_control)
        self.bus.watch_presence(keys.alive(run, keys.ANY) + "/*", self.on_presence)
        self.bus.declare_presence(keys.alive(run, WORLD_ID) + f"/{self.instance}")

    # -- inputs ---------------------------------------------------------------------------------
    def _count(self, what: str, detail: str, *args: object) -> None:
        self.counters[what] += 1
        self.log.warning(detail, *args)

    def _foreign(self, run: str, what: str, robot: str | None = None) -> bool:
        """A message for another run, or (robot given) from a robot not in the troupe."""
        if run != self.run or (robot is not None and robot not in self.troupe.expected):
            name = "wrong_run" if run != self.run else "unknown_robot"
            self._count(name, "%s from %r of run %s", what, robot, run)
            return True
        return False

    def on_presence(self, key: str, alive: bool) -> None:
        robot_id, instance = key.split("/")[-2:]
        with self._changed:
            returning = set(self.troupe.returning)
            self.troupe.on_presence(
                robot_id, instance, alive, count=self._count, note=self.log.warning
            )
            if self.troupe.returning - returning:
                self.admission.resend_at = 0.0  # tell the returned robot at once
            self._changed.notify_all()

    def on_status(self, status: Status) -> None:
        if self._foreign(status.run, "status"):
            return
        with self._changed:
            self.troupe.on_status(status, count=self._count)
            self._changed.notify_all()

    def on_table(self, snapshot: TableSnapshot) -> None:
        self._take_final(snapshot, "table", self.finals.take_table)

    def on_radio_stats(self, stats: RadioStats) -> None:
        self._take_final(stats, "radio stats", self.finals.take_radio_stats)

    def _take_final(self, report: M, what: str, take: Callable[[M], None]) -> None:
        """A robot's table or radio counters, kept for the summary (a final one wins)."""
        if self._foreign(report.run, what, report.robot):
            return
        with self._changed:
            take(report)
            self._changed.notify_all()

    def on_control(self, control: RunControl) -> None:
        if self._foreign(control.run, "control"):
            return
        if control.command == "stop":
            self._stop_requested.set()
        elif control.command == "pause":
            self._paused.set()
        elif control.command == "resume":
            self._paused.clear()
        elif control.command == "change-task" and control.task is not None:
            self.model.task_override = control.task
        with self._changed:
            self._changed.notify_all()

    def request_stop(self) -> None:
        """End the run after the iteration in play (a signal to the world process)."""
        self._stop_requested.set()
        with self._changed:
            self._changed.notify_all()

    def on_action(self, action: Action) -> None:
        if self._foreign(action.run, "action"):
            return
        with self._changed:
            refusal = self.troupe.refusal(
                action, iteration=self.iteration, acted=self._actions, settings=self.settings
            )
            if refusal is not None:
                name, detail, *args = refusal
                self._count(str(name), str(detail), *args)
            else:
                self._actions[action.robot] = action
                # Only the last awaited action ends the wait: waking the main thread for each
                # of 32 actions cost a thread hand-over apiece.
                if self.troupe.all_acted(self._actions):
                    self._changed.notify_all()

    # -- admission ----------------------------------------------------------------------------
    def wait_for_troupe(self, timeout_secs: float) -> bool:
        playing = len(self.resumed) + 1 if self.resumed else None
        return self.admission.wait_for_troupe(timeout_secs, playing=playing)

    def _send_start(self, playing: int | None) -> None:
        roster = dict(self.troupe.accepted)
        self._send_control(
            RunControl(
                run=self.run,
                command="start",
                settings=self.settings,
                roster=roster,
                playing=playing,
            )
        )

    @property
    def paused_secs(self) -> float:
        return self.admission.paused_secs

    @property
    def ready_at(self) -> float | None:
        return self.admission.ready_at

    # -- the run --------------------------------------------------------------------------------
    def play(self) -> WorldOutcome:
        started = time.perf_counter()
        cpu_started = time.process_time()
        records = [entry.record for entry in self.resumed]
        if self.resumed:
            self.model.restore(self.resumed)
            if self.run_log is not None:
                self.run_log.logged_override = self.model.task_override
            self.log.iteration = len(self.resumed)
            self.log.warning("resuming the run after iteration %d", len(self.resumed))
        reason = "completed"
        period = 1.0 / self.options.pace_hz if self.options.pace_hz else 0.0
        for iteration in range(len(self.resumed) + 1, self.settings.iterations + 1):
            if self._stop_requested.is_set():
                reason = "stopped"
                break
            if self._paused.is_set() or period:
                self.send_held()
            while self._paused.is_set() and not self._stop_requested.is_set():
                with self._changed:
                    self.clock.wait(self._changed, 0.5)
            begun = time.perf_counter()
            records.append(self.play_iteration(iteration))
            self.latencies.append(time.perf_counter() - begun)
            if period:
                self.clock.sleep(self._stop_requested, period - (time.perf_counter() - begun))
        wall = time.perf_counter() - started
        self.cpu_seconds = time.process_time() - cpu_started
        self.send_held()
        self.finish()
        played = len(records) - len(self.resumed)
        return WorldOutcome(records, reason == "completed", reason, wall, played)

    def _begin(self, iteration: int) -> int:
        """Send every robot its turn for the iteration; the leader's cue."""
        cue, readings = self.model.begin(iteration, readings=self.settings.robots_read_sensors)
        held, self._held = self._held, None
        before = held[1] if held is not None and held[0] == iteration - 1 else None
        self.turns.send(iteration, cue=cue, readings=readings, reinforcement_before=before)
        return cue

    def _collect_actions(self, iteration: int) -> dict[str, Action]:
        """Wait for every awaited robot's action, up to the action timeout."""
        deadline = self.clock.now() + self.options.action_timeout_secs
        admission = self.admission
        with self._changed:
            while self.troupe.awaited(self._actions) and not self._stop_requested.is_set():
                admission.restart_returned(iteration)
                if not admission.wait_restarting(deadline):
                    break
            admission.restart_returned(iteration)
            return dict(self._actions)

    def play_iteration(self, iteration: int) -> IterationRecord:
        self.admission.pause_while_absent(iteration, send_held=self.send_held)
        with self._changed:
            self.log.iteration = iteration
            self._actions = {}
            self.troupe.returned_in = set()
        cue = self._begin(iteration)
        self.model.move_deferred()
        actions = self._collect_actions(iteration)
        expected = self.troupe.expected
        missing = tuple(r for r in expected if r not in actions)
        if missing:
            timeout = self.options.action_timeout_secs
            absent = ", ".join(missing)
            self._count("missing_action", "no action from %s in %.1f s", absent, timeout)
        chosen = {r: (actions[r].action if r in actions else None) for r in expected}
        reinforcement = self.model.conclude(iteration, cue, chosen)
        leader = actions.get(expected[0])
        heard = {r: actions[r].heard if r in actions else None for r in expected[1:]}
        self.finals.count_misheard(None if leader is None else leader.word, heard)
        record = IterationRecord(
            iteration=iteration,
            cue=cue,
            leader_action=-1 if leader is None else leader.action,
            word=-1 if leader is None or leader.word is None else leader.word,
            follower_actions=tuple(-1 if a is None else a for a in list(chosen.values())[1:]),
            reinforcement=reinforcement,
            heard=tuple(heard.values()),
        )
        watched = self.feed.watched()
        poses = self.model.stage
        if watched:
            self.feed.add(record, chosen=chosen, poses=poses)
        if self.run_log is not None:
            self.run_log.write(record, missing=missing, model=self.model, poses=poses)
        # Logged first: a world killed in between leaves an iteration the robots never learned
        # from (a restarted world plays on after it), never one they learned from unlogged.
        self._held = (iteration, reinforcement, missing)
        return record

    def send_held(self) -> None:
        """Send what waits for the next turn or batch, when none follows at once (the end, a
        pause, a paced run): the last reinforcement on its own, and dashboards the iterations
        they have not had."""
        self.feed.flush()
        if self._held is None:
            return
        iteration, reinforcement, missing = self._held
        self._held = None
        self._send_reinforcement(
            Reinforcement(
                run=self.run, iteration=iteration, reinforcement=reinforcement, missing=missing
            )
        )

    def finish(self, *, wait_secs: float | None = None) -> None:
        """Tell everyone to stop and collect the robots' final tables and statuses."""
        wait_secs = self.final_wait_secs if wait_secs is None else wait_secs
        self.admission.release(self.finals, wait_secs=wait_secs, send_stop=self._send_stop)

    def _send_stop(self, acknowledged: tuple[str, ...]) -> None:
        last = self.iteration
        self._send_control(
            RunControl(run=self.run, command="stop", last_iteration=last, acknowledged=acknowledged)
        )

    # -- what the summary reads -------------------------------------------------------------------
    @property
    def tables(self) -> dict[str, TableSnapshot]:
        return self.finals.tables

    def radio_links(self) -> list[dict[str, object]]:
        return self.finals.radio_links()

    def lexicon(self) -> dict[str, object] | None:
        return self.finals.lexicon(self.settings)
