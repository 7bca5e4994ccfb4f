"""`talkbots dashboard`: one process that turns a run's bus traffic into a live rerun view.

Robots never import rerun; this process subscribes to the world's state, the robots' tables
and radio counters, and logs them: the arena (walls, bookcase, zones, static), robots with their
headings and trails, reinforcement and running success rate, radio traffic, and every learned
table as a labelled heatmap. A blueprint lays it out so it opens readable with no clicking.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import rerun as rr

from bus import keys
from bus.port import BusPort
from deploy.watch.tables import log_table
from schemas.messages import IterationView, RadioStats, RunControl, TableSnapshot, WorldState
from schemas.settings import GameSettings
from world.convergence import convergence_iteration
from world.physics import (
    ARENA_HEIGHT_M,
    ARENA_WIDTH_M,
    BOOKCASE_CENTRE_M,
    BOOKCASE_SIZE_M,
    ROBOT_LENGTH_M,
    ZONES,
)

TIMELINE = "iteration"
#: After the stop, wait this long for every robot's final table.
FINAL_TABLES_WAIT_SECS = 5.0
TRAIL_POINTS = 200
SUCCESS_WINDOW = 50
#: Tables larger than this are drawn as a tensor instead of a grid of labelled cells.
ZONE_COLOURS = {
    "bright": (250, 230, 120, 90),
    "dark": (60, 60, 90, 110),
    "warm": (230, 120, 80, 90),
}
ROBOT_COLOURS = [(230, 80, 60), (60, 140, 230), (80, 190, 90), (200, 120, 220), (240, 170, 40)]


#: Iterations buffered before they are sent as columns (also flushed every 0.2 s).
FLUSH_EVERY = 25
#: After the stop, how long to wait for iterations still on their way.
LAST_STATES_WAIT_SECS = 2.0


@dataclass
class PendingIteration:
    iteration: int
    ids: list[str]
    positions: list[list[float]]
    headings: list[list[float]]
    reinforcement: float
    success_rate: float
    text: str
    level: str


class Dashboard:
    def __init__(self, *, run: str, settings: GameSettings, recording: rr.RecordingStream) -> None:
        self.run = run
        self.settings = settings
        self.ids = settings.robot_ids
        self.rec = recording
        self._lock = threading.Lock()
        self.trails: dict[str, deque[tuple[float, float]]] = {
            r: deque(maxlen=TRAIL_POINTS) for r in self.ids
        }
        self.recent: deque[int] = deque(maxlen=SUCCESS_WINDOW)
        self.history: list[tuple[int, int, bool]] = []  # (reinforcement, cue, clean radio)
        self.last_iteration = 0
        self.pending: list[PendingIteration] = []
        self.finished = threading.Event()
        #: The run's last iteration once the stop came, and when it came.
        self.stop_after: int | None = None
        self.stop_seen_at: float | None = None
        self.final_tables: set[str] = set()
        self.log_static()

    def connect(self, bus: BusPort) -> None:
        run = self.run
        bus.subscribe(keys.state(run), WorldState, self.on_state)
        table, stats = keys.table(run, keys.ANY), keys.radio_stats(run, keys.ANY)
        for key in (table, keys.live(table)):
            bus.subscribe(key, TableSnapshot, self.on_table)
        for key in (stats, keys.live(stats)):
            bus.subscribe(key, RadioStats, self.on_radio_stats)
        bus.subscribe(keys.control(run), RunControl, self.on_control)

    def log_static(self) -> None:
        rec = self.rec
        corners: list[list[float]] = [
            [0, 0],
            [ARENA_WIDTH_M, 0],
            [ARENA_WIDTH_M, ARENA_HEIGHT_M],
            [0, ARENA_HEIGHT_M],
            [0, 0],
        ]
        rec.log("arena/walls", rr.LineStrips2D([corners], colors=[(200, 200, 200)]), static=True)
        rec.log(
            "arena/zones",
            rr.Boxes2D(
                mins=[[z.x_min_m, z.y_min_m] for z in ZONES],
                sizes=[[z.x_max_m - z.x_min_m, z.y_max_m - z.y_min_m] for z in ZONES],
                colors=[ZONE_COLOURS[z.name] for z in ZONES],
                labels=[z.name for z in ZONES],
                draw_order=-10.0,
            ),
            static=True,
        )
        rec.log(
            "arena/bookcase",
            rr.Boxes2D(
                centers=[BOOKCASE_CENTRE_M],
                sizes=[BOOKCASE_SIZE_M],
                colors=[(140, 90, 50)],
                labels=["bookcase"],
            ),
            static=True,
        )

    # -- inputs ---------------------------------------------------------------------------------
    def on_state(self, state: WorldState) -> None:
        if state.run != self.run:
            return
        with self._lock:
            for view in state.iterations:
                if view.iteration > self.last_iteration:
                    self._log_state(view)
            self._finish_if_complete()

    def _log_state(self, state: IterationView) -> None:
        """Buffer one iteration; flush() sends buffered iterations as columns (rerun's cheap
        path), so the dashboard keeps up with the fastest run."""
        ids = [r for r in self.ids if r in state.poses]
        positions = [[state.poses[r].x_m, state.poses[r].y_m] for r in ids]
        headings = [
            [
                ROBOT_LENGTH_M * math.cos(state.poses[r].heading_rad),
                ROBOT_LENGTH_M * math.sin(state.poses[r].heading_rad),
            ]
            for r in ids
        ]
        for robot_id, position in zip(ids, positions, strict=True):
            self.trails[robot_id].append((position[0], position[1]))
        self.recent.append(state.reinforcement)
        label_word, label_action = self.settings.word_label, self.settings.action_label
        said = "nothing" if state.word is None else label_word(state.word)
        heard = ", ".join(
            f"{r} heard {'nothing' if w is None else label_word(w)}" for r, w in state.heard.items()
        )
        acts = ", ".join(
            f"{r} {'-' if a is None else label_action(a)}" for r, a in state.actions.items()
        )
        clean = all(w == state.word for w in state.heard.values())
        self.pending.append(
            PendingIteration(
                iteration=state.iteration,
                ids=ids,
                positions=positions,
                headings=headings,
                reinforcement=float(state.reinforcement),
                success_rate=sum(self.recent) / len(self.recent),
                text=f"it {state.iteration}: cue {state.cue}, leader said {said}; {heard}; "
                f"{acts}; reinforcement {'+' if state.reinforcement else '-'}",
                level="INFO" if clean else "WARN",
            )
        )
        self.history.append((state.reinforcement, state.cue, clean))
        self.last_iteration = state.iteration
        if len(self.pending) >= FLUSH_EVERY:
            self._flush()

    def flush(self) -> None:
        with self._lock:
            self._flush()

    def _flush(self) -> None:
        pending, self.pending = self.pending, []
        if not pending:
            return
        rec = self.rec
        times = [rr.TimeColumn(TIMELINE, sequence=[p.iteration for p in pending])]
        counts = [len(p.ids) for p in pending]
        colours = [
            ROBOT_COLOURS[self.ids.index(r) % len(ROBOT_COLOURS)] for p in pending for r in p.ids
        ]
        labels = [r for p in pending for r in p.ids]
        positions = np.array([xy for p in pending for xy in p.positions], dtype=np.float32)
        vectors = np.array([v for p in pending for v in p.headings], dtype=np.float32)
        rec.send_columns(
            "arena/robots",
            indexes=times,
            columns=rr.Points2D.columns(
                positions=positions,
                labels=labels,
                colors=colours,
                radii=[ROBOT_LENGTH_M / 2] * len(labels),
            ).partition(counts),
        )
        rec.send_columns(
            "arena/headings",
            indexes=times,
            columns=rr.Arrows2D.columns(
                origins=positions, vectors=vectors, colors=colours
            ).partition(counts),
        )
        rec.send_columns(
            "metrics/reinforcement",
            indexes=times,
            columns=rr.Scalars.columns(scalars=[p.reinforcement for p in pending]),
        )
        rec.send_columns(
            "metrics/success_rate",
            indexes=times,
            columns=rr.Scalars.columns(scalars=[p.success_rate for p in pending]),
        )
        rec.send_columns(
            "radio/log",
            indexes=times,
            columns=rr.TextLog.columns(
                text=[p.text for p in pending], level=[p.level for p in pending]
            ),
        )
        last = pending[-1]
        rec.set_time(TIMELINE, sequence=last.iteration)
        rec.log(
            "arena/trails",
            rr.LineStrips2D(
                [list(self.trails[r]) for r in last.ids],
                colors=[ROBOT_COLOURS[self.ids.index(r) % len(ROBOT_COLOURS)] for r in last.ids],
                labels=last.ids,
            ),
        )
        if any(p.iteration % SUCCESS_WINDOW == 0 for p in pending):
            self._log_convergence()

    def _log_convergence(self) -> None:
        converged = convergence_iteration(
            [h[0] for h in self.history],
            [h[1] for h in self.history],
            n_cues=self.settings.n_cues,
            clean=[h[2] for h in self.history],
        )
        text = (
            f"Converged at iteration {converged} (so far)"
            if converged is not None
            else "Not converged yet"
        )
        self.rec.log(
            "summary",
            rr.TextDocument(
                f"# Run {self.run}\n\n{text}; {self.last_iteration} iterations seen.",
                media_type="text/markdown",
            ),
        )

    def on_table(self, snapshot: TableSnapshot) -> None:
        if snapshot.run != self.run or snapshot.robot not in self.ids:
            return
        with self._lock:
            self._flush()
            self.rec.set_time(TIMELINE, sequence=max(snapshot.iteration, 1))
            log_table(self.rec, self.settings, snapshot)
            if snapshot.final:
                self.final_tables.add(snapshot.robot)

    def on_radio_stats(self, stats: RadioStats) -> None:
        if stats.run != self.run:
            return
        with self._lock:
            self.rec.set_time(TIMELINE, sequence=max(stats.iteration, 1))
            base = f"radio/links/{stats.sender}->{stats.robot}"
            for name in ("packets_delivered", "packets_dropped", "words_heard", "words_lost"):
                self.rec.log(f"{base}/{name}", rr.Scalars(float(getattr(stats, name))))

    def on_control(self, control: RunControl) -> None:
        if control.run == self.run and control.command == "stop":
            with self._lock:
                # The last iterations travel at the state's lower priority: the stop can
                # overtake them. Finish once they are in (or the main loop gives up on them).
                self.stop_after = control.last_iteration or 0
                if self.stop_seen_at is None:  # the world repeats its stop
                    self.stop_seen_at = time.monotonic()
                self._finish_if_complete()

    def _finish_if_complete(self, *, give_up: bool = False) -> None:
        if self.stop_after is None or self.finished.is_set():
            return
        if self.last_iteration >= self.stop_after or give_up:
            self._flush()
            self._log_convergence()
            self.finished.set()

    def poll(self) -> None:
        """Flush what is buffered; finish a stopped run whose last iterations never came."""
        with self._lock:
            self._flush()
            overdue = (
                self.stop_seen_at is not None
                and time.monotonic() - self.stop_seen_at > LAST_STATES_WAIT_SECS
            )
            self._finish_if_complete(give_up=overdue)
