"""A population in the dashboard: its arenas side by side, each robot where its body stands on
its arena's floor as the round begins (in a grid, for a log without poses), coloured by its
dialect (the cue -> word map it speaks; grey until it has one for every cue), a migrant's move
drawn as an arrow from its old place to its new one, and per round the all-pairs success
(overall and per arena) and the number of dialects.

It draws from a round's record and the population it left (`world.engines.population`): the
in-process engine's, or a replay of the arenas' round lines (a live run's, a finished run's
folder). A live viewer gets the newest round once a frame and the series every few frames;
a recording saved to a file gets every round."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from deploy.watch.arena_view import LABEL_INK, WALL_COLOUR, Colour, body_colour
from schemas.population import PopulationSettings, RoundRecord
from world.arena_bodies import floor_size
from world.engines.population import Population
from world.physics import ROBOT_LENGTH_M
from world.population import first_arenas, lexicon_of

TIMELINE = "round"
CELL = 1.0
GAP = 1.0
UNSETTLED: Colour = (200, 200, 200)
#: A robot's dot in a grid (a log without poses).
GRID_RADIUS = CELL * 0.3
#: A replayed population's series are sent this many rounds at a time.
SERIES_ROUNDS = 50


class PopulationView:
    def __init__(
        self,
        settings: PopulationSettings,
        recording: rr.RecordingStream,
        *,
        full_detail: bool = False,
    ) -> None:
        self.settings = settings
        self.rec = recording
        self.full_detail = full_detail
        self.columns = math.ceil(math.sqrt(settings.robots))
        self.width = self.columns * CELL
        floor_width_m, floor_height_m = floor_size(settings.robots)
        #: A floor drawn as a box of the grid's width: metres to the drawing's units.
        self.scale = self.width / floor_width_m
        self.height = floor_height_m * self.scale
        self.dialect_index: dict[tuple[int, ...], int] = {}
        self.pending: list[RoundRecord] = []
        self.latest: tuple[RoundRecord, list[tuple[float, float]], list[Colour]] | None = None
        self.moved: dict[int, tuple[tuple[float, float], tuple[float, float]]] = {}
        dealt = first_arenas(settings.robots, settings.arenas)
        #: The robots each arena holds as the next round begins.
        self.held = [
            [r for r, a in enumerate(dealt) if a == arena] for arena in range(settings.arenas)
        ]
        #: Where each robot was at the last stage drawn.
        self.stage_arena_of = list(dealt)
        self.places = self.placed(self.held)
        self.radius = GRID_RADIUS
        self.log_static()

    def log_static(self) -> None:
        arenas, height = self.settings.arenas, self.height
        self.rec.log(
            "population/arenas",
            rr.Boxes2D(
                mins=[[a * (self.width + GAP), 0.0] for a in range(arenas)],
                sizes=[[self.width, height]] * arenas,
                labels=[f"arena {a}" for a in range(arenas)],
                colors=[WALL_COLOUR],
            ),
            static=True,
        )
        names = [f"arena {a}" for a in range(arenas)]
        self.rec.log(
            "population/success",
            rr.SeriesLines(names=["all pairs", *(f"{n} pairs" for n in names)]),
            static=True,
        )
        self.rec.log(
            "population/dialects",
            rr.SeriesLines(names=["dialects", "robots without a complete map"]),
            static=True,
        )

    def place(self, arena: int, slot: int) -> tuple[float, float]:
        row, column = divmod(slot, self.columns)
        rows = (self.settings.robots + self.columns - 1) // self.columns
        return (
            arena * (self.width + GAP) + (column + 0.5) * CELL,
            (row + 0.5) * self.height / max(rows, self.columns),
        )

    def colour(self, lexicon: tuple[int, ...] | None) -> Colour:
        if lexicon is None:
            return UNSETTLED
        index = self.dialect_index.setdefault(lexicon, len(self.dialect_index))
        return body_colour(index)

    def placed(self, members: list[list[int]]) -> list[tuple[float, float]]:
        """Each robot's place: its arena's box, its slot among the arena's members."""
        places: list[tuple[float, float]] = [(0.0, 0.0)] * self.settings.robots
        for arena, held in enumerate(members):
            for slot, robot in enumerate(held):
                places[robot] = self.place(arena, slot)
        return places

    def on_floor(self, arena: int, x_m: float, y_m: float) -> tuple[float, float]:
        return (arena * (self.width + GAP) + x_m * self.scale, y_m * self.scale)

    def standing(self, stage: list[list[list[float]]]) -> list[tuple[float, float]] | None:
        """Each robot where its body stood as the round began (None: the stage does not say
        where every robot held then stood: a log without poses)."""
        if [len(poses) for poses in stage] != [len(held) for held in self.held]:
            return None
        places: list[tuple[float, float]] = [(0.0, 0.0)] * self.settings.robots
        for arena, (held, poses) in enumerate(zip(self.held, stage, strict=True)):
            for robot, (x_m, y_m, _) in zip(held, poses, strict=True):
                places[robot] = self.on_floor(arena, x_m, y_m)
        return places

    def observe(
        self,
        record: RoundRecord,
        population: Population,
        stage: list[list[list[float]]] | None = None,
    ) -> None:
        """Take a round: the population as the round left it, its bodies as it began."""
        places = None if stage is None else self.standing(stage)
        began_in = [0] * self.settings.robots
        for arena, held in enumerate(self.held):
            for robot in held:
                began_in[robot] = arena
        self.held = [population.members(a) for a in range(self.settings.arenas)]
        if places is None:
            places = self.placed(self.held)
            moved = [robot for robot, _, _ in record.migrations]
            self.radius = GRID_RADIUS
        else:
            self.radius = ROBOT_LENGTH_M / 2 * self.scale
            # Drawn as the round began: a migrant's arrow ends where it entered its arena.
            moved = [r for r, arena in enumerate(began_in) if arena != self.stage_arena_of[r]]
            self.stage_arena_of = began_in
        colours = [self.colour(lexicon_of(brain.says())) for brain in population.brains]
        for robot in moved:
            self.moved[robot] = (self.places[robot], places[robot])
        self.places = places
        self.latest = (record, places, colours)
        self.pending.append(record)
        if self.full_detail:
            self.draw_robots()

    def draw_robots(self) -> None:
        if self.latest is None:
            return
        record, places, colours = self.latest
        self.rec.set_time(TIMELINE, sequence=record.round)
        moves = list(self.moved.values())
        self.moved = {}
        parts: list[rr.AsComponents] = [
            rr.Points2D(places, colors=colours, radii=self.radius),
            rr.Boxes2D(
                centers=np.array(places) - np.array([0.0, self.radius * 1.4]),
                sizes=np.zeros((len(places), 2)),
                labels=[f"r{robot}" for robot in range(len(places))],
                colors=[LABEL_INK],
            ),
            rr.Arrows2D(
                origins=[start for start, _ in moves],
                vectors=[[b[0] - a[0], b[1] - a[1]] for a, b in moves],
                colors=[LABEL_INK],
            ),
        ]
        self.rec.log("population/robots", *parts)

    def draw_series(self) -> None:
        pending, self.pending = self.pending, []
        if not pending:
            return
        times = [rr.TimeColumn(TIMELINE, sequence=[r.round for r in pending])]
        success = np.array([[r.success, *r.success_by_arena] for r in pending], dtype=np.float64)
        self.rec.send_columns(
            "population/success", indexes=times, columns=rr.Scalars.columns(scalars=success)
        )
        counts = np.array([[r.dialects, r.unsettled] for r in pending], dtype=np.float64)
        self.rec.send_columns(
            "population/dialects", indexes=times, columns=rr.Scalars.columns(scalars=counts)
        )
        last = pending[-1]
        self.rec.set_time(TIMELINE, sequence=last.round)
        self.rec.log("status", rr.TextDocument(self.status(last), media_type="text/markdown"))

    def status(self, record: RoundRecord) -> str:
        arenas = "\n".join(
            f"arena {a}: success {s:.2f}, dialects {d}"
            for a, (s, d) in enumerate(
                zip(record.success_by_arena, record.dialects_by_arena, strict=True)
            )
        )
        return (
            f"## round {record.round}\n\nall pairs' success {record.success:.2f}; "
            f"{record.dialects} dialects, {record.unsettled} robots without a complete map\n\n"
            f"```\n{arenas}\n```"
        )


def population_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(name="Arenas", origin="/population"),
            rrb.Vertical(
                rrb.TextDocumentView(name="Status", origin="/status"),
                rrb.TimeSeriesView(name="Success", origin="/population/success"),
                rrb.TimeSeriesView(name="Dialects", origin="/population/dialects"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def replay_population(run_dir: Path, recording: rr.RecordingStream) -> int:
    """Draw a finished population run from its arenas' logs; the rounds drawn."""
    from world.engines.population import Replay, arena_rounds

    settings = PopulationSettings.model_validate_json((run_dir / "population.json").read_bytes())
    replay = Replay(settings)
    view = PopulationView(settings, recording, full_detail=True)
    for lines in arena_rounds(run_dir, settings):
        record = replay.take(lines)
        view.observe(record, replay.population, replay.result.stages[-1])
        if record.round % SERIES_ROUNDS == 0:
            view.draw_series()
    view.draw_series()
    return len(replay.result.records)
