"""A robot's checkpoints: taken up when it starts, saved every N iterations (and no more often
than every S seconds) from a thread of their own, flushed when it stops."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Protocol

from agents.brains import Follower, Leader
from agents.checkpoint import CheckpointWriter, checkpoint_path, load_checkpoint, restore_into
from agents.clock import Clock
from agents.radio import RadioLink
from agents.table import TableLearner
from agents.throttle import Throttle


class Tabled(Protocol):
    @property
    def tables(self) -> tuple[TableLearner, ...]: ...


class RobotCheckpoints:
    def __init__(
        self,
        folder: Path | None,
        robot_id: str,
        *,
        every: int,
        min_secs: float,
        clock: Clock,
        where: str = "",
    ) -> None:
        #: None: this robot keeps no checkpoints.
        self.path = None if folder is None else checkpoint_path(folder, robot_id)
        self.throttle = Throttle(every, min_secs, clock)
        self._writer = CheckpointWriter(where=where)

    @property
    def failed(self) -> int:
        return self._writer.failed

    def take_up(
        self, brain: Leader | Follower, link: RadioLink | None, counters: Counter[str]
    ) -> int | None:
        """Restore the saved tables and counters: the iteration they learned through, None if
        there is no checkpoint; ValueError if it does not fit this brain."""
        saved = None if self.path is None else load_checkpoint(self.path)
        if saved is None:
            return None
        if not restore_into(saved, brain, link, counters):
            raise ValueError(f"checkpoint {self.path} does not fit this game")
        return saved.learned_through

    def save_if_due(
        self,
        iteration: int,
        brain: Leader | Follower,
        link: RadioLink | None,
        counters: Counter[str],
    ) -> None:
        if self.path is None or not self.throttle.due(iteration):
            return
        saved = dict(counters)
        if link is not None:
            saved["link_in_burst"] = int(link.in_burst)
            saved.update({f"link_{k}": v for k, v in link.stats.as_dict().items()})
        states = tuple(t.state for t in brain.tables)
        self._writer.submit(self.path, learned_through=iteration, states=states, counters=saved)

    def take_up_tables(self, brain: Tabled) -> int | None:
        """A population robot's tables from its checkpoint: the round they learned through,
        None if there is none; ValueError if it does not fit."""
        saved = None if self.path is None else load_checkpoint(self.path)
        if saved is None:
            return None
        tables = brain.tables
        if [s.successes.shape for s in saved.states] != [t.successes.shape for t in tables]:
            raise ValueError(f"checkpoint {self.path} does not fit this population")
        for table, state in zip(tables, saved.states, strict=True):
            table.state = state
        return saved.learned_through

    def save_tables_if_due(self, round_: int, brain: Tabled, *, now: bool = False) -> None:
        if self.path is None or not (now or self.throttle.due(round_)):
            return
        states = tuple(t.state for t in brain.tables)
        self._writer.submit(self.path, learned_through=round_, states=states, counters={})

    def flush(self, timeout_secs: float) -> bool:
        """Wait until the checkpoints submitted so far are on disk."""
        return self._writer.flush(timeout_secs)
