"""The arena as the dashboard draws it: walls, zones, bookcase and robots.

The viewer draws a label in its entity's colour on a pale box, so every colour here is dark
enough to read on that box (a contrast of at least 4.5:1, the WCAG's for text): pale zone
colours made the zone names unreadable."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import rerun as rr

from deploy.watch.iteration_view import RobotPose
from world.physics import (
    ARENA_HEIGHT_M,
    ARENA_WIDTH_M,
    BOOKCASE_CENTRE_M,
    BOOKCASE_SIZE_M,
    ROBOT_LENGTH_M,
    ZONES,
)

Colour = tuple[int, int, int]

#: The viewer's label box (its light theme), behind every label's text.
LABEL_BACKGROUND: Colour = (235, 235, 235)
MIN_LABEL_CONTRAST = 4.5
#: The text of names that sit on coloured things (zones, robots).
LABEL_INK: Colour = (20, 20, 20)
ZONE_COLOURS: dict[str, Colour] = {
    "bright": (120, 95, 0),
    "dark": (40, 40, 110),
    "warm": (160, 60, 20),
}
BOOKCASE_COLOUR: Colour = (110, 70, 35)
WALL_COLOUR: Colour = (90, 90, 90)
#: The arena's outline: light, so that the names near it stand out.
ARENA_WALL_COLOUR: Colour = (160, 160, 160)
#: Robots, in roster order; also the actions' colours in the lexicon's timeline.
PALETTE: tuple[Colour, ...] = (
    (170, 30, 30),
    (20, 90, 170),
    (20, 110, 40),
    (120, 40, 140),
    (140, 90, 0),
    (0, 110, 110),
    (90, 90, 90),
    (160, 40, 100),
)
TRAIL_POINTS = 200
ZONE_NAME_INSET_M = 0.12
#: A robot's name sits this far above its centre (the view's y grows downwards).
NAME_ABOVE_M = ROBOT_LENGTH_M / 2 + 0.08


def luminance(colour: Colour) -> float:
    """Relative luminance (WCAG 2)."""

    def channel(value: int) -> float:
        c = value / 255
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (channel(v) for v in colour)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(a: Colour, b: Colour) -> float:
    light, dark = sorted((luminance(a), luminance(b)), reverse=True)
    return (light + 0.05) / (dark + 0.05)


def palette_colour(index: int) -> Colour:
    return PALETTE[index % len(PALETTE)]


def body_colour(index: int) -> Colour:
    """A robot's body: its palette colour lightened, so that its name (in ink) stands out
    beside it."""
    r, g, b = palette_colour(index)
    return (r + (255 - r) // 2, g + (255 - g) // 2, b + (255 - b) // 2)


def log_arena(rec: rr.RecordingStream, path: str = "arena", offset_m: float = 0.0) -> None:
    """The arena's walls, zones and bookcase, once (static); `offset_m` shifts it along x."""
    corners: list[tuple[float, float]] = [
        (0.0, 0.0),
        (ARENA_WIDTH_M, 0.0),
        (ARENA_WIDTH_M, ARENA_HEIGHT_M),
        (0.0, ARENA_HEIGHT_M),
    ]
    walls = [[x + offset_m, y] for x, y in [*corners, corners[0]]]
    rec.log(f"{path}/walls", rr.LineStrips2D([walls], colors=[ARENA_WALL_COLOUR]), static=True)
    rec.log(
        f"{path}/zones",
        rr.Boxes2D(
            mins=[[z.x_min_m + offset_m, z.y_min_m] for z in ZONES],
            sizes=[[z.x_max_m - z.x_min_m, z.y_max_m - z.y_min_m] for z in ZONES],
            colors=[ZONE_COLOURS[z.name] for z in ZONES],
            draw_order=-10.0,
        ),
        static=True,
    )
    # The names inside their zones: a box's own label sits under it, outside a view that
    # fits the arena.
    rec.log(
        f"{path}/zone_names",
        rr.Points2D(
            [
                [(z.x_min_m + z.x_max_m) / 2 + offset_m, z.y_min_m + ZONE_NAME_INSET_M]
                for z in ZONES
            ],
            labels=[z.name for z in ZONES],
            colors=[LABEL_INK],
            radii=0.005,
        ),
        static=True,
    )
    rec.log(
        f"{path}/bookcase",
        rr.Boxes2D(
            centers=[[BOOKCASE_CENTRE_M[0] + offset_m, BOOKCASE_CENTRE_M[1]]],
            sizes=[BOOKCASE_SIZE_M],
            colors=[BOOKCASE_COLOUR],
            labels=["bookcase"],
        ),
        static=True,
    )


def heading_vectors(poses: Sequence[RobotPose]) -> list[list[float]]:
    return [
        [ROBOT_LENGTH_M * math.cos(p.heading_rad), ROBOT_LENGTH_M * math.sin(p.heading_rad)]
        for p in poses
    ]


def log_robots(
    rec: rr.RecordingStream,
    ids: Sequence[str],
    poses: Sequence[RobotPose],
    colours: Sequence[Colour],
    trails: Sequence[Sequence[tuple[float, float]]] = (),
    path: str = "arena/robots",
) -> None:
    """The robots of one iteration: bodies labelled with their names, headings and trails,
    in one entity (one message: a viewer's cost is per message more than per point)."""
    positions = np.array([[p.x_m, p.y_m] for p in poses], dtype=np.float32)
    # Each name in ink on its own label box just above its body (a zero-sized box carries
    # it): a label in the body's colour, or over the body, was the hardest text to read.
    parts: list[rr.AsComponents] = [
        rr.Points2D(positions, colors=colours, radii=ROBOT_LENGTH_M / 2),
        rr.Arrows2D(origins=positions, vectors=heading_vectors(poses), colors=colours),
        rr.Boxes2D(
            centers=positions - np.array([0.0, NAME_ABOVE_M], dtype=np.float32),
            sizes=np.zeros_like(positions),
            labels=list(ids),
            colors=[LABEL_INK],
        ),
    ]
    if trails:
        parts.append(rr.LineStrips2D([list(t) for t in trails], colors=colours))
    rec.log(path, *parts)


def send_robot_columns(
    rec: rr.RecordingStream,
    timeline: str,
    iterations: Sequence[int],
    ids: Sequence[Sequence[str]],
    poses: Sequence[Sequence[RobotPose]],
    colours: Sequence[Sequence[Colour]],
    path: str = "arena/robots",
) -> None:
    """Many iterations' robots (bodies, headings, names) as columns: one message for them all,
    a hundred times cheaper per row than logging each (what a saved recording gets)."""
    counts = [len(robots) for robots in ids]
    # As arrays: rerun converted lists of tuples element by element (a fifth of what a saved
    # recording cost the dashboard).
    flat = np.array([pose for row in poses for pose in row], dtype=np.float32).reshape(-1, 3)
    positions, headings_rad = flat[:, :2], flat[:, 2]
    vectors = ROBOT_LENGTH_M * np.stack([np.cos(headings_rad), np.sin(headings_rad)], axis=1)
    painted = np.array([colour for row in colours for colour in row], dtype=np.uint8)
    bodies = rr.Points2D.columns(
        positions=positions, colors=painted, radii=np.full(len(flat), ROBOT_LENGTH_M / 2)
    )
    headings = rr.Arrows2D.columns(origins=positions, vectors=vectors, colors=painted)
    names = rr.Boxes2D.columns(
        centers=positions - np.array([0.0, NAME_ABOVE_M], dtype=np.float32),
        half_sizes=np.zeros_like(positions),
        labels=[robot for row in ids for robot in row],
        colors=np.tile(np.array(LABEL_INK, dtype=np.uint8), (len(flat), 1)),
    )
    rec.send_columns(
        path,
        indexes=[rr.TimeColumn(timeline, sequence=list(iterations))],
        columns=[*bodies.partition(counts), *headings.partition(counts), *names.partition(counts)],
    )
