"""The world's feed to dashboards: each iteration's view, sent in batches at most
STATE_BATCH_SECS apart, and built only while someone listens."""

from __future__ import annotations

from agents.clock import Clock
from bus.port import Sender
from schemas.messages import IterationView, RobotPose, WorldState
from schemas.runfiles import IterationRecord
from world.physics import Pose

#: Iterations go to dashboards in batches at most this far apart (a viewer cannot tell).
STATE_BATCH_SECS = 0.05


class DashboardFeed:
    def __init__(self, send: Sender, *, run: str, scenario: str, clock: Clock) -> None:
        self._send = send
        self.run = run
        self.scenario = scenario
        self.clock = clock
        #: Iterations not yet sent, and when the last batch went.
        self._views: list[IterationView] = []
        self._sent_at = 0.0

    def watched(self) -> bool:
        # With none watching, building the views was a tenth of the world's time.
        return self._send.listened()

    def add(
        self,
        record: IterationRecord,
        *,
        expected: list[str],
        chosen: dict[str, int | None],
        missing: tuple[str, ...],
        poses: dict[str, Pose | None],
    ) -> None:
        # Built from fields the world just checked: no validation (it was a tenth of what a
        # dashboard cost the world).
        self._views.append(
            IterationView.model_construct(
                iteration=record.iteration,
                cue=record.cue,
                actions=chosen,
                word=None if record.word < 0 else record.word,
                heard=dict(zip(expected[1:], record.heard, strict=True)),
                reinforcement=record.reinforcement,
                missing=missing,
                poses={
                    r: RobotPose.model_construct(x_m=p.x_m, y_m=p.y_m, heading_rad=p.heading_rad)
                    for r, p in poses.items()
                    if p is not None
                },
            )
        )
        if self.clock.now() - self._sent_at >= STATE_BATCH_SECS:
            self.flush()

    def flush(self) -> None:
        """Send dashboards the iterations they have not had yet."""
        views, self._views = self._views, []
        self._sent_at = self.clock.now()
        if views:
            state = WorldState.model_construct(
                run=self.run, scenario=self.scenario, iterations=tuple(views)
            )
            self._send(state)
