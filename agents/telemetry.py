"""What a robot reports of itself: its tables (to the world and dashboards), its radio link's
counters, its status, its checkpoints, and at the end what the run cost it."""

from __future__ import annotations

import os
import resource
import time
from collections import Counter
from typing import Literal

from agents.brains import LEADER_BRAINS, Follower, Leader, LeaderDecision
from agents.keeping import RobotCheckpoints
from agents.logs import IterationLog
from agents.radio import RadioLink
from agents.throttle import Throttle
from bus import keys
from bus.port import BusPort, Sender
from schemas.messages import LCD_CHARACTERS, Message, RadioStats, RobotLcd, Status, TableSnapshot
from schemas.names import LEADER_ID
from schemas.processes import Role
from schemas.settings import GameSettings

#: A stopping robot waits this long for its last checkpoint to reach the disk.
CHECKPOINT_FLUSH_SECS = 2.0
#: A robot's status line goes out at most this often: a person reads it, a frame at a time.
LCD_MIN_SECS = 0.1


def lcd_line(
    settings: GameSettings, robot_id: str, row: int, decided: int | LeaderDecision, reinforced: int
) -> str:
    """A robot's 16-character summary of a step it learned from: the leader's cue, action,
    word and reinforcement (`L c0 spin/low +`), a follower's word heard and action taken
    (`f1 hrd high>spin`)."""
    label_action, label_word = settings.action_label, settings.word_label
    if isinstance(decided, LeaderDecision):
        said = f"{label_action(decided.action)}/{label_word(decided.word)}"
        cue, sign = f"L c{row} ", f" {'+' if reinforced else '-'}"
        text = cue + said[: LCD_CHARACTERS - len(cue) - len(sign)] + sign
    else:
        heard = row % (settings.n_words + 1)
        word = label_word(heard) if heard < settings.n_words else "--"
        text = f"{robot_id} hrd {word}>{label_action(decided)}"
    return text[:LCD_CHARACTERS]


def table_snapshot(
    brain: Leader | Follower, *, run: str, robot_id: str, role: Role, iteration: int, final: bool
) -> TableSnapshot:
    """The robot's tables after it learned from `iteration` (several tables: their rows in
    order, `parts` their row counts)."""
    tables = brain.tables
    word_map = brain.word_map if isinstance(brain, LEADER_BRAINS) else None
    return TableSnapshot(
        run=run,
        iteration=iteration,
        robot=robot_id,
        role=role,
        successes=tuple(tuple(row) for t in tables for row in t.successes.tolist()),
        tries=tuple(tuple(row) for t in tables for row in t.tries.tolist()),
        word_map=word_map,
        parts=tuple(t.state.rows for t in tables) if len(tables) > 1 else (),
        final=final,
    )


def link_stats(
    link: RadioLink, *, run: str, robot_id: str, iteration: int, final: bool, sender: str
) -> RadioStats:
    fields = {
        "run": run,
        "iteration": iteration,
        "robot": robot_id,
        "sender": sender,
        "final": final,
        **link.stats.as_dict(),
    }
    return RadioStats.model_validate(fields)


def status(
    counters: Counter[str],
    *,
    run: str,
    robot_id: str,
    instance: str,
    role: Role,
    state: Literal["ready", "stopping"],
) -> Status:
    return Status(
        run=run,
        robot=robot_id,
        instance=instance,
        role=role,
        pid=os.getpid(),
        state=state,
        counters=dict(counters),
    )


class RunCost:
    """The process's CPU from when it said ready to now, and its peak memory."""

    def __init__(self) -> None:
        self._cpu_at_ready: float | None = None

    def ready(self) -> None:
        self._cpu_at_ready = time.process_time()

    def count(self, counters: Counter[str]) -> None:
        counters["peak_rss_kib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        if self._cpu_at_ready is not None:
            counters["cpu_ms_in_run"] = round(1000 * (time.process_time() - self._cpu_at_ready))


class Reporter:
    """A robot's outputs about itself: the ready status, the periodic table snapshots and
    checkpoints, and at the end its final table, radio counters and status, kept to say
    again until the world acknowledges them."""

    def __init__(
        self,
        bus: BusPort,
        *,
        run: str,
        robot_id: str,
        role: Role,
        instance: str,
        counters: Counter[str],
        snapshots: Throttle,
        checkpoints: RobotCheckpoints,
        log: IterationLog,
    ) -> None:
        self.bus = bus
        self.run, self.robot_id, self.role, self.instance = run, robot_id, role, instance
        self.counters = counters
        self.snapshots = snapshots
        self.checkpoints = checkpoints
        self.log = log
        self.cost = RunCost()
        #: The robot whose radio this one hears: the game's leader (known at the start).
        self.sender = LEADER_ID
        self.finals: list[tuple[Sender, Message]] = []
        # Periodic snapshots go to dashboards only, and only while one listens: the world
        # takes the final ones (32 robots' periodic ones were a fifth of its messages).
        self._send_table = bus.sender(keys.live(keys.table(run, robot_id)), lossy=True)
        self._send_final_table = bus.sender(keys.table(run, robot_id))
        self._send_radio_stats = bus.sender(keys.live(keys.radio_stats(run, robot_id)), lossy=True)
        self._send_final_radio_stats = bus.sender(keys.radio_stats(run, robot_id))
        self._send_status = bus.sender(keys.status(run, robot_id))
        self._send_lcd = bus.sender(keys.lcd(run, robot_id), lossy=True)
        self._lcd_due = Throttle(1, LCD_MIN_SECS, snapshots.clock)

    def _status(self, state: Literal["ready", "stopping"]) -> Status:
        where = {"run": self.run, "robot_id": self.robot_id, "instance": self.instance}
        return status(self.counters, **where, role=self.role, state=state)

    def _table(self, brain: Leader | Follower, iteration: int, *, final: bool) -> TableSnapshot:
        role = self.role
        return table_snapshot(
            brain, run=self.run, robot_id=self.robot_id, role=role, iteration=iteration, final=final
        )

    def _link(self, link: RadioLink, iteration: int, *, final: bool) -> RadioStats:
        robot_id = self.robot_id
        return link_stats(
            link,
            run=self.run,
            robot_id=robot_id,
            iteration=iteration,
            final=final,
            sender=self.sender,
        )

    def ready(self) -> None:
        self.cost.ready()
        self._send_status(self._status("ready"))

    def learned(self, iteration: int, brain: Leader | Follower, link: RadioLink | None) -> None:
        """Checkpoint and publish the tables when they are due."""
        self.checkpoints.save_if_due(iteration, brain, link, self.counters)
        if self.snapshots.due(iteration) and self._send_table.listened():
            self._send_table(self._table(brain, iteration, final=False))
            if link is not None:
                self._send_radio_stats(self._link(link, iteration, final=False))

    def stepped(
        self,
        settings: GameSettings | None,
        step: tuple[int, int, int | LeaderDecision],
        reinforced: int,
    ) -> None:
        """Say the status line of a step learned from, when due and someone listens."""
        iteration, row, decided = step
        if settings is None or not self._lcd_due.due(iteration) or not self._send_lcd.listened():
            return
        text = lcd_line(settings, self.robot_id, row, decided, reinforced)
        self._send_lcd(RobotLcd(run=self.run, iteration=iteration, robot=self.robot_id, text=text))

    def stop(self, brain: Leader | Follower | None, link: RadioLink | None, iteration: int) -> None:
        """Flush the checkpoints and say the final messages (after `iteration`)."""
        if brain is not None:
            self.finals.append((self._send_final_table, self._table(brain, iteration, final=True)))
        if link is not None:
            stats = self._link(link, iteration, final=True)
            self.finals.append((self._send_final_radio_stats, stats))
        if not self.checkpoints.flush(CHECKPOINT_FLUSH_SECS):
            self.log.warning("the last checkpoint was not on disk in %.0f s", CHECKPOINT_FLUSH_SECS)
        if self.checkpoints.failed:
            self.counters["checkpoint_failures"] = self.checkpoints.failed
        self.counters["rejected_payloads"] = sum(self.bus.counters.rejected.values())
        self.cost.count(self.counters)
        self.finals.append((self._send_status, self._status("stopping")))
        self.resend_finals()

    def resend_finals(self) -> None:
        for send, message in self.finals:
            send(message)
