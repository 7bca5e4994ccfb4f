"""The world's writing of the run's log: one LogEntry line per iteration, flushed at once (a
world killed mid-run leaves every iteration it concluded), a changed task on the first
iteration it judged."""

from __future__ import annotations

import time
from typing import IO

from schemas.runfiles import IterationRecord, LogEntry, entry_values
from schemas.task import Task
from world.model import WorldModel
from world.poses import PoseTable


class RunLog:
    def __init__(self, file: IO[str]) -> None:
        self.file = file
        #: The changed task last written (written again only when it changes).
        self.logged_override: Task | None = None

    def write(
        self,
        record: IterationRecord,
        *,
        missing: tuple[str, ...],
        model: WorldModel,
        poses: PoseTable,
    ) -> None:
        override = model.task_override
        changed = override if override is not self.logged_override else None
        self.logged_override = override
        # at: epoch seconds the iteration ended.
        values = entry_values(
            record,
            missing=missing,
            at=round(time.time(), 4),
            poses=poses.rounded(),
            task_override=changed,
        )
        line = LogEntry.line_of(values)
        self.file.write(line + "\n")
        self.file.flush()
