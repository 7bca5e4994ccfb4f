"""A population's live dashboard: every arena sends it each round's log line (the arenas wait
for it before their first round), and it learns the games again, as the launcher's records
do, to colour each robot by its dialect. A round is drawn once every arena's line of it is in,
in order; the run is over when every arena said it ended."""

from __future__ import annotations

import json
import logging
import threading
import time
import uuid
from collections import Counter
from typing import Any

import rerun as rr

from bus import keys
from deploy.watch.dashboard import FRAME_SECS, SLOW_FRAME_SECS
from deploy.watch.population_view import PopulationView, population_blueprint
from deploy.watch.viewer import Sink
from schemas.population import PopulationSettings
from schemas.population_messages import ArenaLog, PopulationEnd
from schemas.transport import TransportSettings
from world.engines.population import Replay

log = logging.getLogger("talkbots.dashboard")
#: After every arena ended, how long to wait for round lines still on their way.
LAST_ROUNDS_WAIT_SECS = 5.0


class PopulationWatcher:
    def __init__(self, run: str, settings: PopulationSettings, view: PopulationView) -> None:
        self.run, self.settings, self.view = run, settings, view
        self.replay = Replay(settings)
        self.lines: dict[int, dict[int, dict[str, Any]]] = {}
        self.ended: set[int] = set()
        self.ended_at: float | None = None
        self.counters: Counter[str] = Counter()
        self.finished = threading.Event()
        self._lock = threading.Lock()
        self._slow_at = -SLOW_FRAME_SECS

    @property
    def next_round(self) -> int:
        return len(self.replay.result.records) + 1

    def on_round_line(self, message: ArenaLog) -> None:
        if message.run != self.run:
            return
        with self._lock:
            for text in message.lines:
                try:
                    line = json.loads(text)
                    round_, arena = int(line["round"]), int(line["arena"])
                except (ValueError, KeyError, TypeError):
                    self.counters["unreadable_round_line"] += 1
                    log.warning("[run %s] dropped an unreadable round line", self.run)
                    continue
                if round_ >= self.next_round and 0 <= arena < self.settings.arenas:
                    self.lines.setdefault(round_, {})[arena] = line
            self._take_complete_rounds()

    def _take_complete_rounds(self) -> None:
        while len(self.lines.get(self.next_round, {})) == self.settings.arenas:
            lines = list(self.lines.pop(self.next_round).values())
            record = self.replay.take(lines)
            self.view.observe(record, self.replay.population, self.replay.result.stages[-1])
        self._finish_if_complete()

    def on_end(self, end: PopulationEnd) -> None:
        if end.run != self.run:
            return
        with self._lock:
            self.ended.add(end.arena)
            if len(self.ended) == self.settings.arenas and self.ended_at is None:
                self.ended_at = time.monotonic()
            self._finish_if_complete()

    def _finish_if_complete(self, *, give_up: bool = False) -> None:
        every_round = self.next_round > self.settings.rounds
        if self.ended_at is not None and (every_round or give_up) and not self.finished.is_set():
            self._frame(slow=True)
            self.finished.set()

    def frame(self) -> None:
        with self._lock:
            self._frame()
            overdue = self.ended_at is not None and (
                time.monotonic() - self.ended_at > LAST_ROUNDS_WAIT_SECS
            )
            if overdue:
                log.warning(
                    "[run %s] the arenas ended; rounds from %d never came whole",
                    self.run,
                    self.next_round,
                )
            self._finish_if_complete(give_up=overdue)

    def _frame(self, *, slow: bool = False) -> None:
        if not self.view.full_detail:
            self.view.draw_robots()
        now = time.monotonic()
        if slow or now - self._slow_at >= SLOW_FRAME_SECS:
            self._slow_at = now
            self.view.draw_series()


def population_dashboard_main(
    *,
    run: str,
    settings: PopulationSettings,
    transport: TransportSettings,
    sink: Sink,
    stop: threading.Event,
) -> int:
    """Watch a population on the bus until every arena ended (or `stop` is set)."""
    from bus.session import ZenohBus

    recording = rr.RecordingStream("talkbots", recording_id=run)
    sink.open(recording, population_blueprint())
    view = PopulationView(settings, recording, full_detail=sink.mode == "save")
    watcher = PopulationWatcher(run, settings, view)
    with ZenohBus(transport) as bus:
        bus.subscribe(keys.arena(run, keys.ANY, "rounds"), ArenaLog, watcher.on_round_line)
        bus.subscribe(keys.arena(run, keys.ANY, "end"), PopulationEnd, watcher.on_end)
        bus.declare_presence(keys.alive(run, f"dashboard-{uuid.uuid4().hex[:12]}"))
        while not stop.is_set() and not watcher.finished.is_set():
            watcher.finished.wait(FRAME_SECS)
            watcher.frame()
        sink.keep_serving(f"population {run} is over", stop)
    recording.flush()
    recording.disconnect()
    return 0
