"""The world process's logic: the iteration clock, the reinforcement and the run's log.

Like the robot node it is driven through a BusPort. It waits for the whole troupe, then for
each iteration sends every robot its turn (readings, the leader's cue, the reinforcement of the
iteration before), waits for every robot's action (a robot that is late counts as acting
wrongly), moves the bodies, and logs the iteration; its reinforcement goes out with the next
turn, or on its own when no turn follows at once (the end, a pause).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import IO, Any

from bus import keys
from bus.port import BusPort
from schemas.messages import (
    Action,
    IterationView,
    RadioStats,
    Reinforcement,
    RobotPose,
    RunControl,
    SensorReading,
    Status,
    TableSnapshot,
    Turn,
    WorldState,
)
from schemas.processes import Absent, WorldOptions
from schemas.runfiles import IterationRecord, LogEntry
from schemas.settings import GameSettings, Task, robot_ids
from world.lexicon import lexicon_from_tables, snapshot_tables
from world.model import WorldModel

log = logging.getLogger("talkbots.world")
START_RESEND_SECS = 0.5
#: Iterations go to dashboards in batches at most this far apart (a viewer cannot tell).
STATE_BATCH_SECS = 0.05
OBSERVER_PREFIX = "dashboard-"
WORLD_ID = "world"


def newer(candidate: TableSnapshot | RadioStats, held: TableSnapshot | RadioStats | None) -> bool:
    """Whether a snapshot should replace the one held: a final one wins, then the later."""
    if held is None:
        return True
    return (candidate.final, candidate.iteration) >= (held.final, held.iteration)


@dataclass
class Troupe:
    """Who is present (robot id -> instances) and who the world accepted."""

    expected: list[str]
    present: dict[str, list[str]] = field(default_factory=dict)
    accepted: dict[str, str] = field(default_factory=dict)
    ready: set[str] = field(default_factory=set)
    statuses: dict[str, Status] = field(default_factory=dict)
    gone: set[str] = field(default_factory=set)


@dataclass
class WorldOutcome:
    records: list[IterationRecord]
    completed: bool
    reason: str
    wall_seconds: float
    counters: dict[str, int]
    tables: dict[str, TableSnapshot]
    statuses: dict[str, Status]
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
        log_file: IO[str] | None = None,
        action_timeout_secs: float = 10.0,
        pace_hz: float | None = None,
        final_wait_secs: float = 15.0,
        observers: int = 0,
        absent: Absent = "pause",
        absent_timeout_secs: float = 60.0,
        resumed: list[LogEntry] | None = None,
    ) -> None:
        self.bus = bus
        #: The log of the world process this one replaces: it plays on after its last entry.
        self.resumed = resumed or []
        #: While a robot is gone: "pause" (start no iteration until it is back, or until
        #: absent_timeout_secs have passed) or "go-on" (play on, the robot recorded missing).
        self.absent = absent
        self.absent_timeout_secs = absent_timeout_secs
        self.settings = settings
        self.run = run
        self.instance = instance
        self.log_file = log_file
        self.action_timeout_secs = action_timeout_secs
        self.pace_hz = pace_hz
        self.final_wait_secs = final_wait_secs
        #: Dashboards to wait for before the first iteration, so they see the whole run.
        self.observers = observers
        self.observers_present: set[str] = set()
        #: Robots that came back mid-run and have not said ready yet, and when to tell them
        #: to start again.
        self.returning: set[str] = set()
        self._returned_in: set[str] = set()
        #: Seconds the world spent paused for absent robots.
        self.paused_secs = 0.0
        #: This iteration's turns, kept to send again to a robot that comes back.
        self._turns: dict[str, Turn] = {}
        #: (iteration, reinforcement, missing) concluded but not sent yet: the next turn
        #: carries it.
        self._held: tuple[int, int, tuple[str, ...]] | None = None
        #: Iterations not yet sent to dashboards, and when the last batch went.
        self._views: list[IterationView] = []
        self._views_sent_at = 0.0
        self._returning_resend_at = 0.0
        #: Seconds each iteration took, and when (epoch seconds) the troupe was ready.
        self.latencies: list[float] = []
        self.ready_at: float | None = None
        #: CPU seconds this process spent playing (all its threads).
        self.cpu_seconds = 0.0
        self.troupe = Troupe(expected=robot_ids(settings.robots))
        # The world process always moves the bodies: the log and the dashboard show them.
        self.model = WorldModel(settings, self.troupe.expected, physics=True)
        #: The changed task last written to the log (written again only when it changes).
        self._logged_override: Task | None = None
        self.counters: Counter[str] = Counter()
        self.iteration = 0
        self.tables: dict[str, TableSnapshot] = {}
        self.radio_stats: dict[str, RadioStats] = {}
        #: Words a follower decoded as another word than the leader said (corruption).
        self.misheard: Counter[str] = Counter()
        self._actions: dict[str, Action] = {}
        self._changed = threading.Condition()
        self._stop_requested = threading.Event()
        self._paused = threading.Event()
        self._send_reinforcement = bus.sender(keys.reinforcement(run))
        self._send_control = bus.sender(keys.control(run))
        self._send_state = bus.sender(keys.state(run), lossy=True)
        self._send_turn = {rid: bus.sender(keys.turn(run, rid)) for rid in self.troupe.expected}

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
            log_file=log_file,
            action_timeout_secs=options.action_timeout_secs,
            pace_hz=options.pace_hz,
            observers=options.observers,
            absent=options.absent,
            absent_timeout_secs=options.absent_timeout_secs,
            resumed=resumed,
        )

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
        log.warning("[run %s world it %d] " + detail, self.run, self.iteration, *args)

    def on_presence(self, key: str, alive: bool) -> None:
        parts = key.split("/")
        robot_id, instance = parts[-2], parts[-1]
        if robot_id == WORLD_ID:
            return
        if robot_id.startswith(OBSERVER_PREFIX):
            with self._changed:
                (self.observers_present.add if alive else self.observers_present.discard)(instance)
                self._changed.notify_all()
            return
        with self._changed:
            troupe = self.troupe
            if robot_id not in troupe.expected:
                self._count("unknown_robot", "unknown robot %r is present", robot_id)
                return
            instances = troupe.present.setdefault(robot_id, [])
            if alive and instance not in instances:
                instances.append(instance)
                if len(instances) > 1:
                    self._count(
                        "duplicate_robot_id",
                        "a second robot calls itself %s (instance %s); keeping %s",
                        robot_id,
                        instance,
                        instances[0],
                    )
            elif not alive and instance in instances:
                instances.remove(instance)
                if troupe.accepted.get(robot_id) == instance:
                    troupe.gone.add(robot_id)
                    log.warning(
                        "[run %s world it %d] robot %s left", self.run, self.iteration, robot_id
                    )
            self._accept_returning(robot_id)
            self._changed.notify_all()

    def _accept_returning(self, robot_id: str) -> None:
        """A robot whose accepted instance left, and that is present again (restarted), is
        accepted as its new instance and told to start again (under the lock)."""
        troupe = self.troupe
        instances = troupe.present.get(robot_id, [])
        if robot_id not in troupe.gone or not instances:
            return
        troupe.accepted[robot_id] = instances[-1]
        troupe.gone.discard(robot_id)
        troupe.ready.discard(robot_id)
        self._returned_in.add(robot_id)
        self.counters["robot_returned"] += 1
        self.returning.add(robot_id)
        self._returning_resend_at = 0.0
        log.warning(
            "[run %s world it %d] robot %s is back as instance %s",
            self.run,
            self.iteration,
            robot_id,
            instances[-1],
        )

    def on_status(self, status: Status) -> None:
        if status.run != self.run:
            self._count("wrong_run", "status for run %s", status.run)
            return
        with self._changed:
            if status.robot not in self.troupe.expected:
                self._count("unknown_robot", "status from unknown robot %r", status.robot)
                return
            accepted = self.troupe.accepted.get(status.robot)
            if accepted is not None and status.instance != accepted:
                self._count("duplicate_robot_id", "status from a second %s", status.robot)
                return
            self.troupe.statuses[status.robot] = status
            if status.state == "ready":
                self.troupe.ready.add(status.robot)
                self.returning.discard(status.robot)
            self._changed.notify_all()

    def on_table(self, snapshot: TableSnapshot) -> None:
        if snapshot.run != self.run or snapshot.robot not in self.troupe.expected:
            self._count("unknown_robot", "table from %r of run %s", snapshot.robot, snapshot.run)
            return
        with self._changed:
            # Periodic snapshots travel at a lower priority than the final one and can arrive
            # after it: never let them replace it.
            if newer(snapshot, self.tables.get(snapshot.robot)):
                self.tables[snapshot.robot] = snapshot
            self._changed.notify_all()

    def on_radio_stats(self, stats: RadioStats) -> None:
        if stats.run != self.run or stats.robot not in self.troupe.expected:
            self._count("unknown_robot", "radio stats from %r of run %s", stats.robot, stats.run)
            return
        with self._changed:
            if newer(stats, self.radio_stats.get(stats.robot)):
                self.radio_stats[stats.robot] = stats
            self._changed.notify_all()

    def radio_links(self) -> list[dict[str, Any]]:
        """summary.json's radio.links: one object per sender -> receiver pair."""
        links = []
        for robot_id in self.troupe.expected[1:]:
            stats = self.radio_stats.get(robot_id)
            entry: dict[str, Any] = {"sender": "leader", "receiver": robot_id}
            if stats is not None:
                entry.update(
                    stats.model_dump(
                        exclude={
                            "kind",
                            "schema_version",
                            "run",
                            "robot",
                            "sender",
                            "final",
                            "iteration",
                        }
                    )
                )
            entry["words_misheard"] = self.misheard[robot_id]
            entry["final"] = stats is not None and stats.final
            links.append(entry)
        return links

    def request_stop(self) -> None:
        """End the run after the iteration in play (a signal to the world process)."""
        self._stop_requested.set()
        with self._changed:
            self._changed.notify_all()

    def on_control(self, control: RunControl) -> None:
        if control.run != self.run:
            self._count("wrong_run", "control for run %s", control.run)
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

    def on_action(self, action: Action) -> None:
        if action.run != self.run:
            self._count("wrong_run", "action for run %s", action.run)
            return
        with self._changed:
            robot_id = action.robot
            if robot_id not in self.troupe.expected:
                self._count("unknown_robot", "action from unknown robot %r", robot_id)
            elif action.instance != self.troupe.accepted.get(robot_id):
                self._count(
                    "duplicate_robot_id",
                    "action from an unaccepted %s (instance %s)",
                    robot_id,
                    action.instance,
                )
            elif action.iteration < self.iteration:
                self._count(
                    "stale_action", "action of %s for past iteration %d", robot_id, action.iteration
                )
            elif action.iteration > self.iteration:
                self._count(
                    "future_action",
                    "action of %s for future iteration %d",
                    robot_id,
                    action.iteration,
                )
            elif robot_id in self._actions:
                self._count("duplicate_action", "second action of %s", robot_id)
            elif action.action >= self.settings.n_actions:
                self._count(
                    "invalid_action",
                    "%s chose action %d of %d",
                    robot_id,
                    action.action,
                    self.settings.n_actions,
                )
            elif robot_id == "leader" and (
                action.word is None or action.word >= self.settings.n_words
            ):
                self._count("invalid_action", "leader said word %s", action.word)
            else:
                self._actions[robot_id] = action
                self._changed.notify_all()

    # -- the run --------------------------------------------------------------------------------
    def wait_for_troupe(self, timeout_secs: float) -> bool:
        """Accept the first instance of every robot id, tell them to start, wait until all are
        ready. False if the troupe is not complete in time (or a stop was requested)."""
        deadline = time.monotonic() + timeout_secs
        with self._changed:
            while not all(self.troupe.present.get(r) for r in self.troupe.expected) or (
                len(self.observers_present) < self.observers
            ):
                if self._stop_requested.is_set() or not self._wait_until(deadline):
                    return False
            for robot_id in self.troupe.expected:
                self.troupe.accepted[robot_id] = self.troupe.present[robot_id][0]
        start = RunControl(
            run=self.run,
            command="start",
            settings=self.settings,
            roster=dict(self.troupe.accepted),
            playing=len(self.resumed) + 1 if self.resumed else None,
        )
        # Robots answer a start with "ready" once they see the whole troupe; repeat the start
        # now and then in case a robot's subscriptions reached the world after it went out.
        with self._changed:
            resend_at = 0.0
            while self.troupe.ready != set(self.troupe.expected):
                now = time.monotonic()
                if self._stop_requested.is_set() or now >= deadline:
                    return False
                if now >= resend_at:
                    self._send_control(start)
                    resend_at = now + START_RESEND_SECS
                self._wait_until(min(deadline, resend_at))
        self.ready_at = time.time()
        log.info("[run %s world it 0] troupe of %d ready", self.run, len(self.troupe.expected))
        return True

    def _awaited(self, expected: list[str]) -> list[str]:
        """The robots whose action the world still waits for: not the ones that are gone
        (the run goes on without them) nor one that came back during this iteration (its
        inputs for it went out before it was there)."""
        skip = self.troupe.gone | self._returned_in
        return [r for r in expected if r not in self._actions and r not in skip]

    def _send_turns(self, robot_ids: list[str]) -> None:
        for robot_id in robot_ids:
            self._send_turn[robot_id](self._turns[robot_id])

    def send_held(self) -> None:
        """Send what waits for the next turn or batch, when none follows at once (the end, a
        pause, a paced run): the last reinforcement on its own, and dashboards the iterations
        they have not had."""
        self.flush_views()
        if self._held is None:
            return
        iteration, reinforcement, missing = self._held
        self._held = None
        self._send_reinforcement(
            Reinforcement(
                run=self.run, iteration=iteration, reinforcement=reinforcement, missing=missing
            )
        )

    def _restart_returned(self, iteration: int, *, inputs: bool = True) -> None:
        """Tell a returned robot (and everyone, for the new roster) to take up the run, and
        give it this iteration's inputs again (others drop them as duplicates)."""
        now = time.monotonic()
        if not self.returning or now < self._returning_resend_at:
            return
        self._returning_resend_at = now + START_RESEND_SECS
        self._send_control(
            RunControl(
                run=self.run,
                command="start",
                settings=self.settings,
                roster=dict(self.troupe.accepted),
                playing=iteration,
            )
        )
        if inputs:
            self._send_turns(sorted(self.returning))

    def _wait_restarting(self, deadline: float) -> bool:
        """Wait for a change, waking in time to tell returning robots again; False once the
        deadline has passed (under the lock)."""
        wake = min(deadline, self._returning_resend_at) if self.returning else deadline
        return self._wait_until(wake) or time.monotonic() < deadline

    def _wait_until(self, deadline: float) -> bool:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        self._changed.wait(remaining)
        return True

    def play(self) -> WorldOutcome:
        started = time.perf_counter()
        cpu_started = time.process_time()
        records = [entry.record for entry in self.resumed]
        if self.resumed:
            self.model.restore(self.resumed)
            self._logged_override = self.model.task_override
            log.warning(
                "[run %s world it %d] resuming the run after iteration %d",
                self.run,
                len(self.resumed),
                len(self.resumed),
            )
        reason = "completed"
        period = 1.0 / self.pace_hz if self.pace_hz else 0.0
        for iteration in range(len(self.resumed) + 1, self.settings.iterations + 1):
            if self._stop_requested.is_set():
                reason = "stopped"
                break
            if self._paused.is_set() or period:
                self.send_held()
            while self._paused.is_set() and not self._stop_requested.is_set():
                with self._changed:
                    self._changed.wait(0.5)
            begun = time.perf_counter()
            records.append(self.play_iteration(iteration))
            self.latencies.append(time.perf_counter() - begun)
            if period:
                self._stop_requested.wait(max(0.0, period - (time.perf_counter() - begun)))
        wall = time.perf_counter() - started
        self.cpu_seconds = time.process_time() - cpu_started
        self.send_held()
        self.finish()
        return WorldOutcome(
            records,
            reason == "completed",
            reason,
            wall,
            dict(self.counters),
            dict(self.tables),
            dict(self.troupe.statuses),
            len(records) - len(self.resumed),
        )

    def _pause_while_absent(self, iteration: int) -> None:
        """With absent = "pause": wait, before an iteration, for gone robots to come back."""
        if self.absent != "pause":
            return
        with self._changed:
            if not self.troupe.gone and not self.returning:
                return
            self.send_held()
            gone = sorted(self.troupe.gone | self.returning)
            log.warning(
                "[run %s world it %d] pausing: %s gone", self.run, iteration, ", ".join(gone)
            )
            paused = time.monotonic()
            deadline = paused + self.absent_timeout_secs
            # Until every robot is back and has said ready (so it hears the next iteration).
            while (self.troupe.gone or self.returning) and not self._stop_requested.is_set():
                self._restart_returned(iteration, inputs=False)
                if not self._wait_restarting(deadline):
                    break
            waited = time.monotonic() - paused
            self.paused_secs += waited
            if self.troupe.gone:
                log.warning(
                    "[run %s world it %d] going on without %s after %.0f s",
                    self.run,
                    iteration,
                    ", ".join(sorted(self.troupe.gone)),
                    waited,
                )
            else:
                log.warning(
                    "[run %s world it %d] resuming after %.2f s", self.run, iteration, waited
                )

    def play_iteration(self, iteration: int) -> IterationRecord:
        self._pause_while_absent(iteration)
        with self._changed:
            self.iteration = iteration
            self._actions = {}
            self._returned_in = set()
        cue, readings = self.model.begin(iteration)
        held, self._held = self._held, None
        before = held[1] if held is not None and held[0] == iteration - 1 else None
        self._turns = {
            robot_id: Turn(
                run=self.run,
                iteration=iteration,
                robot=robot_id,
                sensors=SensorReading(**vars(readings[robot_id])),
                cue=cue if index == 0 else None,
                reinforcement_before=before,
            )
            for index, robot_id in enumerate(self.troupe.expected)
        }
        self._send_turns(self.troupe.expected)
        deadline = time.monotonic() + self.action_timeout_secs
        expected = self.troupe.expected
        with self._changed:
            while self._awaited(expected) and not self._stop_requested.is_set():
                self._restart_returned(iteration)
                if not self._wait_restarting(deadline):
                    break
            self._restart_returned(iteration)
            actions = dict(self._actions)
        missing = tuple(r for r in expected if r not in actions)
        if missing:
            self._count(
                "missing_action",
                "no action from %s in %.1f s",
                ", ".join(missing),
                self.action_timeout_secs,
            )
        chosen = {r: (actions[r].action if r in actions else None) for r in expected}
        reinforcement = self.model.conclude(iteration, cue, chosen)
        leader = actions.get("leader")
        heard = tuple(actions[r].heard if r in actions else None for r in expected[1:])
        if leader is not None:
            for robot_id, word in zip(expected[1:], heard, strict=True):
                if word is not None and word != leader.word:
                    self.misheard[robot_id] += 1
        record = IterationRecord(
            iteration=iteration,
            cue=cue,
            leader_action=-1 if leader is None else leader.action,
            word=-1 if leader is None or leader.word is None else leader.word,
            follower_actions=tuple(
                -1 if a is None else a for a in (chosen[r] for r in expected[1:])
            ),
            reinforcement=reinforcement,
            heard=heard,
        )
        # The dashboard's view; built only when someone watches (with none, building it was
        # a tenth of the world's time per iteration).
        if self._send_state.listened():
            self._views.append(self._view(record, chosen, missing))
            if time.monotonic() - self._views_sent_at >= STATE_BATCH_SECS:
                self.flush_views()
        if self.log_file is not None:
            override = self.model.task_override
            changed = override if override is not self._logged_override else None
            self._logged_override = override
            entry = LogEntry.of(
                record,
                missing=missing,
                at=round(time.time(), 4),
                poses={r: self._pose_json(r) for r in expected},
                task_override=changed,
            )
            self.log_file.write(entry.line() + "\n")
            self.log_file.flush()
        # Logged first: a world killed in between leaves an iteration the robots never learned
        # from (a restarted world plays on after it), never one they learned from unlogged.
        self._held = (iteration, reinforcement, missing)
        return record

    def _view(
        self, record: IterationRecord, chosen: dict[str, int | None], missing: tuple[str, ...]
    ) -> IterationView:
        expected = self.troupe.expected
        poses = {r: self.model.pose(r) for r in expected}
        return IterationView(
            iteration=record.iteration,
            cue=record.cue,
            actions=chosen,
            word=None if record.word < 0 else record.word,
            heard=dict(zip(expected[1:], record.heard, strict=True)),
            reinforcement=record.reinforcement,
            missing=missing,
            poses={
                r: RobotPose(x_m=p.x_m, y_m=p.y_m, heading_rad=p.heading_rad)
                for r, p in poses.items()
                if p is not None
            },
        )

    def flush_views(self) -> None:
        """Send dashboards the iterations they have not had yet."""
        views, self._views = self._views, []
        self._views_sent_at = time.monotonic()
        if views:
            self._send_state(
                WorldState(run=self.run, scenario=self.settings.scenario, iterations=tuple(views))
            )

    def _pose_json(self, robot_id: str) -> tuple[float, float, float]:
        pose = self.model.pose(robot_id)
        assert pose is not None
        return (round(pose.x_m, 4), round(pose.y_m, 4), round(pose.heading_rad, 4))

    def finish(self, *, wait_secs: float | None = None) -> None:
        """Tell everyone to stop and collect the robots' final tables and statuses."""
        wait_secs = self.final_wait_secs if wait_secs is None else wait_secs
        deadline = time.monotonic() + wait_secs
        with self._changed:

            def final(r: str) -> bool:
                return (
                    (t := self.tables.get(r)) is not None
                    and t.final
                    and (s := self.troupe.statuses.get(r)) is not None
                    and s.state == "stopping"
                    and (r == "leader" or ((q := self.radio_stats.get(r)) is not None and q.final))
                )

            def stop(acknowledged: tuple[str, ...]) -> None:
                self._send_control(
                    RunControl(
                        run=self.run,
                        command="stop",
                        last_iteration=self.iteration,
                        acknowledged=acknowledged,
                    )
                )

            # The stop goes out again whenever another robot's finals are in, so each robot
            # leaves as soon as the world holds them, and now and then in case one was lost.
            told: tuple[str, ...] | None = None
            resend_at = 0.0
            while True:
                done = tuple(r for r in self.troupe.expected if final(r))
                if done != told or time.monotonic() >= resend_at:
                    stop(done)
                    told, resend_at = done, time.monotonic() + START_RESEND_SECS
                if len(done) == len(self.troupe.expected):
                    break
                if time.monotonic() >= deadline:
                    log.warning(
                        "[run %s world it %d] final tables missing from %s",
                        self.run,
                        self.iteration,
                        [
                            r
                            for r in self.troupe.expected
                            if r not in self.tables or not self.tables[r].final
                        ],
                    )
                    break
                self._wait_until(min(deadline, resend_at))

    def lexicon(self) -> dict[str, Any] | None:
        leader = self.tables.get("leader")
        followers = {r: self.tables.get(r) for r in self.troupe.expected[1:]}
        if leader is None or any(f is None for f in followers.values()):
            return None
        return lexicon_from_tables(
            self.settings,
            leader=snapshot_tables(leader),
            word_map=leader.word_map,
            followers={r: snapshot_tables(f) for r, f in followers.items() if f is not None},
        )
