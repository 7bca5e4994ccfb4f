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
from typing import Any
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from bus import keys
from bus.port import BusPort
from schemas.messages import IterationView, RadioStats, RunControl, TableSnapshot, WorldState
from schemas.settings import MANNERS, GameSettings, action_name, robot_ids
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
MAX_LABELLED_CELLS = 1600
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


def blueprint(ids: list[str]) -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(name="Arena", origin="/arena"),
            rrb.Vertical(
                rrb.Tabs(
                    *(rrb.Spatial2DView(name=f"table {r}", origin=f"/tables/{r}") for r in ids)
                ),
                rrb.TimeSeriesView(name="Reinforcement", origin="/metrics"),
                rrb.TimeSeriesView(name="Radio", origin="/radio/links"),
                rrb.TextLogView(name="Radio log", origin="/radio/log"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def cell_colour(value: float) -> tuple[int, int, int]:
    """Success rate 0..1 from dark blue to yellow."""
    value = min(max(value, 0.0), 1.0)
    return (int(30 + 220 * value), int(40 + 190 * value), int(120 - 90 * value))


class Dashboard:
    def __init__(self, *, run: str, settings: GameSettings, recording: rr.RecordingStream) -> None:
        self.run = run
        self.settings = settings
        self.ids = robot_ids(settings.robots)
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
        bus.subscribe(keys.table(run, keys.ANY), TableSnapshot, self.on_table)
        bus.subscribe(keys.radio_stats(run, keys.ANY), RadioStats, self.on_radio_stats)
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
            self._log_table(snapshot)
            if snapshot.final:
                self.final_tables.add(snapshot.robot)

    def _log_table(self, snapshot: TableSnapshot) -> None:
        path = f"tables/{snapshot.robot}"
        if not snapshot.parts:
            rows, columns = self.table_labels(snapshot)
            self._log_grid(path, snapshot.successes, snapshot.tries, rows, columns)
            return
        # A compositional robot's tables: the verb table, then the modifier table.
        start = 0
        for part, size in enumerate(snapshot.parts):
            rows, columns = self.part_labels(snapshot, part, size)
            grid = slice(start, start + size)
            name = ("verbs", "modifiers")[part] if len(snapshot.parts) == 2 else f"part{part}"
            self._log_grid(
                f"{path}/{name}", snapshot.successes[grid], snapshot.tries[grid], rows, columns
            )
            start += size

    def _log_grid(
        self,
        path: str,
        successes: tuple[tuple[float, ...], ...],
        tries: tuple[tuple[float, ...], ...],
        rows: list[str],
        columns: list[str],
    ) -> None:
        rates = [
            [s / n if n > 0 else 0.0 for s, n in zip(srow, nrow, strict=True)]
            for srow, nrow in zip(successes, tries, strict=True)
        ]
        self.rec.log(f"{path}/successes", rr.Tensor(list(successes), dim_names=["row", "choice"]))
        self.rec.log(f"{path}/tries", rr.Tensor(list(tries), dim_names=["row", "choice"]))
        if len(rows) * len(columns) > MAX_LABELLED_CELLS:
            return
        # One pixel per cell (rows down, choices across), labelled beside and inside.
        pixels = np.array(
            [
                [
                    cell_colour(rate) if n else (50, 50, 50)
                    for rate, n in zip(rrow, nrow, strict=True)
                ]
                for rrow, nrow in zip(rates, tries, strict=True)
            ],
            dtype=np.uint8,
        )
        self.rec.log(f"{path}/heatmap", rr.Image(pixels))
        centres = [[j + 0.5, i + 0.5] for i in range(len(rows)) for j in range(len(columns))]
        values = [
            f"{rates[i][j]:.2f} ({tries[i][j]:g})"
            for i in range(len(rows))
            for j in range(len(columns))
        ]
        self.rec.log(f"{path}/values", rr.Points2D(centres, labels=values, radii=0.01))
        self.rec.log(
            f"{path}/axes",
            rr.Points2D(
                [[-0.6, i + 0.5] for i in range(len(rows))]
                + [[j + 0.5, -0.3] for j in range(len(columns))],
                labels=rows + columns,
                radii=0.01,
                colors=[(255, 255, 255)],
            ),
        )

    def part_labels(
        self, snapshot: TableSnapshot, part: int, size: int
    ) -> tuple[list[str], list[str]]:
        """Labels of one of a compositional robot's tables (0: verbs, 1: modifiers)."""
        names = (
            [action_name(m) for m in range(size)] if part == 0 else [n for n, _ in MANNERS[:size]]
        )
        prefix = "vm"[part]
        if snapshot.role == "follower":
            words = size - 1
            return [f"{prefix}{w}" for w in range(words)] + ["(silence)"], names[:words]
        if snapshot.word_map is None:
            columns = [f"{names[c % size]}/{prefix}{c // size}" for c in range(size * size)]
        else:
            offset = 0 if part == 0 else len(snapshot.word_map) - size
            columns = [f"{names[a]}/{prefix}{snapshot.word_map[offset + a]}" for a in range(size)]
        return names, columns

    def table_labels(self, snapshot: TableSnapshot) -> tuple[list[str], list[str]]:
        settings = self.settings
        label_action, label_word = settings.action_label, settings.word_label
        if snapshot.role == "leader":
            rows = [f"cue {c}" for c in range(len(snapshot.tries))]
            if snapshot.word_map is None:
                columns = [
                    f"{label_action(c % settings.n_actions)}/{label_word(c // settings.n_actions)}"
                    for c in range(settings.leader_choices)
                ]
            else:
                columns = [
                    f"{label_action(a)}/{label_word(snapshot.word_map[a])}"
                    for a in range(settings.n_actions)
                ]
            return rows, columns
        rows = []
        words = settings.n_words
        for row in range(len(snapshot.tries)):
            context, heard = divmod(row, words + 1)
            name = label_word(heard) if heard < words else "(silence)"
            rows.append(name if settings.contexts == 1 else f"{name} c{context}")
        return rows, [label_action(a) for a in range(settings.n_actions)]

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


def dashboard_main(
    *,
    run: str,
    settings: GameSettings,
    transport: Any,
    mode: str,
    save_path: str | None,
    url: str | None,
    web_port: int | None,
    grpc_port: int | None,
    stop: threading.Event,
) -> int:
    """Open the recording's sink, watch the run until it stops (or `stop` is set)."""
    import uuid

    from bus.session import ZenohBus

    ids = robot_ids(settings.robots)
    recording = rr.RecordingStream("talkbots", recording_id=run)
    layout = blueprint(ids)
    if mode == "save":
        assert save_path is not None
        recording.save(save_path, default_blueprint=layout)
    elif mode == "spawn":
        recording.spawn(default_blueprint=layout)
    elif mode == "url":
        recording.connect_grpc(url, default_blueprint=layout)
    else:
        proxy = recording.serve_grpc(grpc_port=grpc_port, default_blueprint=layout)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=proxy)
        print(f"dashboard: http://127.0.0.1:{web_port}/?url={quote(proxy, safe='')}", flush=True)
    dashboard = Dashboard(run=run, settings=settings, recording=recording)
    instance = uuid.uuid4().hex[:12]
    with ZenohBus(transport) as bus:
        dashboard.connect(bus)
        bus.declare_presence(keys.alive(run, f"dashboard-{instance}") + f"/{instance}")
        while not stop.is_set() and not dashboard.finished.is_set():
            dashboard.finished.wait(0.2)
            dashboard.poll()
        if dashboard.finished.is_set():
            deadline = FINAL_TABLES_WAIT_SECS
            waited = threading.Event()
            while len(dashboard.final_tables) < len(ids) and deadline > 0 and not stop.is_set():
                waited.wait(0.1)
                deadline -= 0.1
        while mode == "web" and not stop.is_set():
            stop.wait(0.5)  # keep serving the finished run until told to stop
    dashboard.flush()
    recording.flush()
    recording.disconnect()
    return 0
