"""The world's feed to dashboards: each iteration's view, sent as columns in batches at most
STATE_BATCH_SECS apart, and built only while someone listens."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from agents.clock import Clock
from bus.port import Sender
from schemas.messages import WorldState
from schemas.runfiles import IterationRecord
from world.poses import PoseTable

#: Iterations go to dashboards in batches at most this far apart (a viewer cannot tell).
STATE_BATCH_SECS = 0.05


@dataclass
class Columns:
    """The iterations not sent yet, a list per column of the state message."""

    iterations: list[int] = field(default_factory=list)
    cues: list[int] = field(default_factory=list)
    words: list[int | None] = field(default_factory=list)
    reinforcements: list[int] = field(default_factory=list)
    actions: list[tuple[int | None, ...]] = field(default_factory=list)
    heard: list[tuple[int | None, ...]] = field(default_factory=list)
    poses: list[tuple[float, ...]] = field(default_factory=list)


class DashboardFeed:
    def __init__(
        self, send: Sender, *, run: str, scenario: str, robot_ids: list[str], clock: Clock
    ) -> None:
        self._send = send
        self.run = run
        self.scenario = scenario
        self.robot_ids = tuple(robot_ids)
        self.clock = clock
        self._columns = Columns()
        self._sent_at = 0.0

    def watched(self) -> bool:
        # With none watching, building the views was a tenth of the world's time.
        return self._send.listened()

    def add(
        self, record: IterationRecord, *, chosen: dict[str, int | None], poses: PoseTable
    ) -> None:
        """One iteration, from values the world just checked (the world process always moves
        the bodies: every robot has a pose)."""
        columns = self._columns
        columns.iterations.append(record.iteration)
        columns.cues.append(record.cue)
        columns.words.append(None if record.word < 0 else record.word)
        columns.reinforcements.append(record.reinforcement)
        columns.actions.append(tuple(chosen[r] for r in self.robot_ids))
        columns.heard.append(record.heard)
        columns.poses.append(poses.numbers_of(self.robot_ids))
        if self.clock.now() - self._sent_at >= STATE_BATCH_SECS:
            self.flush()

    def flush(self) -> None:
        """Send dashboards the iterations they have not had yet."""
        columns, self._columns = self._columns, Columns()
        self._sent_at = self.clock.now()
        if columns.iterations:
            # Built from the world's own values: no validation (a tenth of what a dashboard
            # cost the world).
            rows: dict[str, Any] = {name: tuple(column) for name, column in vars(columns).items()}
            state = WorldState.model_construct(
                run=self.run, scenario=self.scenario, robots=self.robot_ids, **rows
            )
            self._send(state)
