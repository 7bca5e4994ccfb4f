"""A population in the dashboard: its arenas side by side, each robot in the arena it is in,
coloured by its dialect (the cue -> word map it speaks; grey until it has one for every cue),
a migrant's move drawn as an arrow from its old place to its new one, and per round the
all-pairs success (overall and per arena) and the number of dialects.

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
from world.engines.population import Population
from world.population import first_arenas, lexicon_of

TIMELINE = "round"
CELL = 1.0
GAP = 1.0
UNSETTLED: Colour = (200, 200, 200)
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
        self.dialect_index: dict[tuple[int, ...], int] = {}
        self.pending: list[RoundRecord] = []
        self.latest: tuple[RoundRecord, list[tuple[float, float]], list[Colour]] | None = None
        self.moved: dict[int, tuple[tuple[float, float], tuple[float, float]]] = {}
        dealt = first_arenas(settings.robots, settings.arenas)
        self.places = self.placed(
            [[r for r, a in enumerate(dealt) if a == arena] for arena in range(settings.arenas)]
        )
        self.log_static()

    def log_static(self) -> None:
        arenas, height = self.settings.arenas, self.width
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
        return (arena * (self.width + GAP) + (column + 0.5) * CELL, (row + 0.5) * CELL)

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

    def observe(self, record: RoundRecord, population: Population) -> None:
        """Take a round (the population as the round left it)."""
        places = self.placed([population.members(a) for a in range(self.settings.arenas)])
        colours = [self.colour(lexicon_of(brain.says())) for brain in population.brains]
        for robot, _, _ in record.migrations:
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
            rr.Points2D(places, colors=colours, radii=CELL * 0.3),
            rr.Boxes2D(
                centers=np.array(places) - np.array([0.0, CELL * 0.42]),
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
        view.observe(record, replay.population)
        if record.round % SERIES_ROUNDS == 0:
            view.draw_series()
    view.draw_series()
    return len(replay.result.records)
