"""`talkbots dashboard`: one process that turns a run's bus traffic into a rerun view.

Robots never import rerun; this process subscribes to the world's state, the robots' tables,
radio counters and status lines, and logs them: the arena, robots with headings and trails,
the robots' LCD lines, communicative success and topographic similarity, the lexicon's
timeline, radio traffic and every learned table.

What it sends a live viewer is bounded, whatever the run's rate, in messages a second (one
per entity logged): the robots' poses once a frame (FRAME_SECS); every SLOW_FRAME_SECS the
series (one point each), the counters, the LCD lines (one entity for all robots), the status
and the timeline; a table when it changed, at most every TABLE_SECS. A viewer takes in at
most 10 ms of messages a frame it draws, and a browser drawing in software draws about one
frame a second: sent a dozen messages a second, it fell 20 s behind a run and stayed there.
A recording saved to a file (`full_detail`) keeps every iteration's poses, success, radio
and LCD line.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from operator import attrgetter

import rerun as rr

from bus import keys
from bus.port import BusPort
from deploy.analysis.language_metrics import topographic_similarity
from deploy.watch.arena_view import (
    TRAIL_POINTS,
    body_colour,
    log_arena,
    log_robots,
    send_robot_columns,
)
from deploy.watch.iteration_view import IterationView, views_of
from deploy.watch.lexicon_view import LexiconTimeline, radio_line
from deploy.watch.tables import log_table
from schemas.messages import (
    RadioStats,
    RobotLcd,
    RunControl,
    TableSnapshot,
    WorldState,
)
from schemas.settings import GameSettings
from world.convergence import ConvergenceWatch

TIMELINE = "iteration"
#: The robots are drawn this often; the series, the counters, the LCD lines, the status, the
#: timeline, the convergence and the topographic similarity every SLOW_FRAME_SECS; a robot's
#: table when it changed, at most every TABLE_SECS and TABLES_PER_FRAME a frame.
FRAME_SECS = 1.0
SLOW_FRAME_SECS = 4.0
TABLE_SECS = 8.0
TABLES_PER_FRAME = 1
#: After the stop, wait this long for every robot's final table.
FINAL_TABLES_WAIT_SECS = 5.0
#: After the stop, how long to wait for iterations still on their way.
LAST_STATES_WAIT_SECS = 2.0
SUCCESS_WINDOW = 50
#: Exchanges the live topographic similarity is measured over (its cost grows as the square:
#: 200 were most of the dashboard's own time).
TOPOGRAPHY_WINDOW = 50
#: A live viewer gets at most this many radio lines a slow frame: faults first, then the newest.
RADIO_LINES_PER_FRAME = 10
#: A live viewer gets the newest LCD lines of this many robots a slow frame, as one message.
LCD_LINES_PER_FRAME = 8
RADIO_COUNTERS = ("packets_delivered", "packets_dropped", "words_heard", "words_lost")


@dataclass
class Pending:
    """Iterations seen since the last frame."""

    views: list[IterationView] = field(default_factory=list)
    success: list[float] = field(default_factory=list)
    #: Per view: whether every follower heard the leader's word (its radio line a fault if not).
    clean: list[bool] = field(default_factory=list)


class Dashboard:
    def __init__(
        self,
        *,
        run: str,
        settings: GameSettings,
        recording: rr.RecordingStream,
        full_detail: bool = False,
    ) -> None:
        self.run = run
        self.settings = settings
        self.ids = settings.robot_ids
        self.colours = [body_colour(i) for i in range(len(self.ids))]
        self.rec = recording
        self.full_detail = full_detail
        self._lock = threading.Lock()
        self.trails = {r: deque[tuple[float, float]](maxlen=TRAIL_POINTS) for r in self.ids}
        self.recent: deque[int] = deque(maxlen=SUCCESS_WINDOW)
        self.exchanges: deque[tuple[int, int]] = deque(maxlen=TOPOGRAPHY_WINDOW)
        self.convergence = ConvergenceWatch(n_cues=settings.n_cues)
        self.timeline = LexiconTimeline(settings)
        self.last_iteration = 0
        self.pending = Pending()
        self.fresh: list[IterationView] = []
        self.tables: dict[str, TableSnapshot] = {}
        self.tables_shown: dict[str, TableSnapshot] = {}
        self.tables_shown_at: dict[str, float] = {}
        self.links: dict[str, RadioStats] = {}
        self.links_shown: dict[str, RadioStats] = {}
        self.lcd: dict[str, RobotLcd] = {}
        self.lcd_shown: dict[str, RobotLcd] = {}
        #: A file gets every line that came; a live viewer the newest of each robot.
        self.lcd_backlog: list[RobotLcd] = []
        self.converged: int | None = None
        self._slow_at = -1.0
        self.finished = threading.Event()
        #: The run's last iteration once the stop came, and when it came.
        self.stop_after: int | None = None
        self.stop_seen_at: float | None = None
        self.final_tables: set[str] = set()
        log_arena(self.rec)

    def connect(self, bus: BusPort) -> None:
        run = self.run
        bus.subscribe(keys.state(run), WorldState, self.on_state)
        table, stats = keys.table(run, keys.ANY), keys.radio_stats(run, keys.ANY)
        for key in (table, keys.live(table)):
            bus.subscribe(key, TableSnapshot, self.on_table)
        for key in (stats, keys.live(stats)):
            bus.subscribe(key, RadioStats, self.on_radio_stats)
        bus.subscribe(keys.lcd(run, keys.ANY), RobotLcd, self.on_lcd)
        bus.subscribe(keys.control(run), RunControl, self.on_control)

    # -- inputs: kept, drawn at the next frame --------------------------------------------------
    def on_state(self, state: WorldState) -> None:
        if state.run != self.run:
            return
        with self._lock:
            for view in views_of(state):
                if view.iteration > self.last_iteration:
                    self.observe(view)
            self._finish_if_complete()

    def observe(self, view: IterationView) -> None:
        for robot_id, pose in view.poses.items():
            if robot_id in self.trails:
                self.trails[robot_id].append((pose.x_m, pose.y_m))
        self.recent.append(view.reinforcement)
        clean = all(w == view.word for w in view.heard.values())
        self.convergence.observe(view.iteration, view.reinforcement, view.cue, clean=clean)
        if view.word is not None:
            self.exchanges.append((view.cue, view.word))
        self.timeline.observe(view)
        self.fresh.append(view)
        pending = self.pending
        pending.views.append(view)
        pending.success.append(sum(self.recent) / len(self.recent))
        pending.clean.append(clean)
        self.last_iteration = view.iteration

    def on_table(self, snapshot: TableSnapshot) -> None:
        if snapshot.run != self.run or snapshot.robot not in self.ids:
            return
        with self._lock:
            shown = self.tables.get(snapshot.robot)
            if shown is None or snapshot.final or snapshot.iteration >= shown.iteration:
                self.tables[snapshot.robot] = snapshot
            if snapshot.final:
                self.final_tables.add(snapshot.robot)

    def on_radio_stats(self, stats: RadioStats) -> None:
        if stats.run != self.run:
            return
        with self._lock:
            self.links[f"{stats.sender}->{stats.robot}"] = stats

    def on_lcd(self, line: RobotLcd) -> None:
        if line.run != self.run or line.robot not in self.ids:
            return
        with self._lock:
            shown = self.lcd.get(line.robot)
            if shown is None or line.iteration >= shown.iteration:
                self.lcd[line.robot] = line
            if self.full_detail:
                self.lcd_backlog.append(line)

    def on_control(self, control: RunControl) -> None:
        if control.run == self.run and control.command == "stop":
            with self._lock:
                # The last iterations travel at the state's lower priority: the stop can
                # overtake them. Finish once they are in (or the main loop gives up on them).
                self.stop_after = control.last_iteration or 0
                if self.stop_seen_at is None:  # the world repeats its stop
                    self.stop_seen_at = time.monotonic()
                self._finish_if_complete()

    # -- frames ---------------------------------------------------------------------------------
    def poll(self) -> None:
        """Draw a frame; finish a stopped run whose last iterations never came."""
        with self._lock:
            self._frame()
            overdue = (
                self.stop_seen_at is not None
                and time.monotonic() - self.stop_seen_at > LAST_STATES_WAIT_SECS
            )
            self._finish_if_complete(give_up=overdue)

    def flush(self) -> None:
        with self._lock:
            self._frame(slow=True)

    def _frame(self, *, slow: bool = False) -> None:
        now = time.monotonic()
        slow = slow or now - self._slow_at >= SLOW_FRAME_SECS
        fresh, self.fresh = self.fresh, []
        if fresh:
            self._draw_robots(fresh)
        self._draw_tables()
        if slow and self.last_iteration:
            self._slow_at = now
            pending, self.pending = self.pending, Pending()
            if pending.views:
                self._draw_series(pending)
            self._draw_counters()
            self._draw_slow()
            self.rec.set_time(TIMELINE, sequence=self.last_iteration)
            self.rec.log("status", rr.TextDocument(self._status(), media_type="text/markdown"))

    def _draw_robots(self, fresh: list[IterationView]) -> None:
        """Every iteration's poses into a file (as columns); a live viewer gets the newest,
        with the trails, once a frame."""
        last = fresh[-1]
        ids = [r for r in self.ids if r in last.poses]
        colours = [self.colours[self.ids.index(r)] for r in ids]
        trails = [self.trails[r] for r in ids]
        if not self.full_detail:
            self.rec.set_time(TIMELINE, sequence=last.iteration)
            log_robots(self.rec, ids, [last.poses[r] for r in ids], colours, trails)
            return
        who = [[r for r in self.ids if r in v.poses] for v in fresh]
        send_robot_columns(
            self.rec,
            TIMELINE,
            [v.iteration for v in fresh],
            who,
            [[v.poses[r] for r in robots] for v, robots in zip(fresh, who, strict=True)],
            [[self.colours[self.ids.index(r)] for r in robots] for robots in who],
        )
        self.rec.set_time(TIMELINE, sequence=last.iteration)
        self.rec.log("arena/robots", rr.LineStrips2D([list(t) for t in trails], colors=colours))

    def _draw_series(self, pending: Pending) -> None:
        rec = self.rec
        times = [rr.TimeColumn(TIMELINE, sequence=[v.iteration for v in pending.views])]
        if self.full_detail:
            rec.send_columns(
                "metrics/reinforcement",
                indexes=times,
                columns=rr.Scalars.columns(scalars=[float(v.reinforcement) for v in pending.views]),
            )
        if self.full_detail:
            rec.send_columns(
                "metrics/communicative_success",
                indexes=times,
                columns=rr.Scalars.columns(scalars=pending.success),
            )
        else:  # a point a frame: what a plot of the whole run can show
            rec.set_time(TIMELINE, sequence=pending.views[-1].iteration)
            rec.log("metrics/communicative_success", rr.Scalars(pending.success[-1]))
        # Lines are written only for the views sent: a live viewer gets a few of them.
        chosen = list(zip(pending.views, pending.clean, strict=True))
        if not self.full_detail and len(chosen) > RADIO_LINES_PER_FRAME:
            faults = [line for line in chosen if not line[1]]
            newest = [line for line in chosen if line[1]][-RADIO_LINES_PER_FRAME:]
            picked = (faults + newest)[:RADIO_LINES_PER_FRAME]
            chosen = sorted(picked, key=lambda line: line[0].iteration)
        rec.send_columns(
            "radio/log",
            indexes=[rr.TimeColumn(TIMELINE, sequence=[v.iteration for v, _ in chosen])],
            columns=rr.TextLog.columns(
                text=[radio_line(v, self.timeline) for v, _ in chosen],
                level=["INFO" if clean else "WARN" for _, clean in chosen],
            ),
        )

    def _draw_tables(self) -> None:
        """A table when it changed: to a file every one, to a live viewer the final ones and
        one more a frame, the longest unshown first, each at most every TABLE_SECS."""
        now = time.monotonic()
        changed = [r for r, table in self.tables.items() if self.tables_shown.get(r) is not table]
        if not self.full_detail:
            finals = [r for r in changed if self.tables[r].final]
            due = [
                r
                for r in changed
                if r not in finals and now - self.tables_shown_at.get(r, -TABLE_SECS) >= TABLE_SECS
            ]
            due.sort(key=lambda r: self.tables_shown_at.get(r, -TABLE_SECS))
            changed = finals + due[:TABLES_PER_FRAME]
        for robot_id in changed:
            snapshot = self.tables[robot_id]
            self.tables_shown_at[robot_id] = now
            self.rec.set_time(TIMELINE, sequence=max(snapshot.iteration, 1))
            log_table(self.rec, self.settings, snapshot, tensors=self.full_detail or snapshot.final)
            self.tables_shown[robot_id] = snapshot

    def _draw_counters(self) -> None:
        rec = self.rec
        if self.links != self.links_shown:
            # Every link's counters as one entity's series: one message, however many links.
            links = sorted(self.links)
            names = [f"{link} {n}" for link in links for n in RADIO_COUNTERS]
            if sorted(self.links_shown) != links:
                rec.log("radio/links", rr.SeriesLines(names=names), static=True)
            rec.set_time(TIMELINE, sequence=self.last_iteration)
            values = [float(getattr(self.links[k], n)) for k in links for n in RADIO_COUNTERS]
            rec.log("radio/links", rr.Scalars(values))
            self.links_shown = dict(self.links)
        backlog, self.lcd_backlog = self.lcd_backlog, []
        for robot_id in dict.fromkeys(line.robot for line in backlog):
            lines = [line for line in backlog if line.robot == robot_id]
            rec.send_columns(
                f"robots/{robot_id}/lcd",
                indexes=[rr.TimeColumn(TIMELINE, sequence=[line.iteration for line in lines])],
                columns=rr.TextLog.columns(text=[line.text for line in lines]),
            )
            self.lcd_shown[robot_id] = lines[-1]
        if not self.full_detail:
            self._draw_live_lcd()

    def _draw_live_lcd(self) -> None:
        """The newest lines of the robots longest unshown, all in one entity (a viewer pays per
        message, and a message is an entity's); the status panel shows every robot's newest."""
        unshown = [r for r, line in self.lcd.items() if self.lcd_shown.get(r) is not line]
        unshown.sort(key=lambda r: self.lcd_shown[r].iteration if r in self.lcd_shown else 0)
        lines = sorted(
            (self.lcd[r] for r in unshown[:LCD_LINES_PER_FRAME]), key=attrgetter("iteration")
        )
        if not lines:
            return
        self.rec.send_columns(
            "robots/lcd",
            indexes=[rr.TimeColumn(TIMELINE, sequence=[line.iteration for line in lines])],
            columns=rr.TextLog.columns(text=[line.text for line in lines]),
        )
        for line in lines:
            self.lcd_shown[line.robot] = line

    def _draw_slow(self) -> None:
        rec = self.rec
        self.converged = self.convergence.iteration
        rec.set_time(TIMELINE, sequence=self.last_iteration)
        self.timeline.log(rec, converged=self.converged)
        similarity = self._topography()
        if similarity is not None:
            rec.log("metrics/topographic_similarity", rr.Scalars(similarity))

    def _topography(self) -> float | None:
        if len(self.exchanges) < 2:
            return None
        words = self.settings.utterance_words
        meanings = [words(cue) for cue, _ in self.exchanges]
        messages = [words(word) for _, word in self.exchanges]
        value = topographic_similarity(meanings, messages)
        return value if value == value else None  # NaN: every distance alike

    def _status(self) -> str:
        converged = (
            f"converged at iteration {self.converged}"
            if self.converged is not None
            else "not converged yet"
        )
        success = sum(self.recent) / len(self.recent) if self.recent else 0.0
        lines = [self.lcd[r].text if r in self.lcd else "" for r in self.ids]
        panel = "\n".join(f"{line:<16}" for line in lines)
        return (
            f"## iteration {self.last_iteration}\n\n"
            f"run {self.run}: {converged}; success {success:.2f} over the last "
            f"{len(self.recent)}\n\n```\n{panel}\n```"
        )

    def _finish_if_complete(self, *, give_up: bool = False) -> None:
        if self.stop_after is None or self.finished.is_set():
            return
        if self.last_iteration >= self.stop_after or give_up:
            self._frame(slow=True)
            self.finished.set()
