"""The dashboard's view of learned tables: each robot's table (a compositional robot's two)
as a heatmap of success rates, labelled by cue, word and action, with the raw tensors."""

from __future__ import annotations

import numpy as np
import rerun as rr

from schemas.messages import TableSnapshot
from schemas.names import MANNERS, action_name
from schemas.settings import GameSettings

#: Above this many cells a table is logged as tensors only: labels would be unreadable.
MAX_LABELLED_CELLS = 1600


def cell_colour(value: float) -> tuple[int, int, int]:
    """Success rate 0..1 from dark blue to yellow."""
    value = min(max(value, 0.0), 1.0)
    return (int(30 + 220 * value), int(40 + 190 * value), int(120 - 90 * value))


def log_table(rec: rr.RecordingStream, settings: GameSettings, snapshot: TableSnapshot) -> None:
    """A robot's table(s) as heatmaps of success rates, with their tensors."""
    path = f"tables/{snapshot.robot}"
    if not snapshot.parts:
        rows, columns = table_labels(settings, snapshot)
        log_grid(rec, path, snapshot.successes, snapshot.tries, rows, columns)
        return
    # A compositional robot's tables: the verb table, then the modifier table.
    start = 0
    for part, size in enumerate(snapshot.parts):
        rows, columns = part_labels(snapshot, part, size)
        grid = slice(start, start + size)
        name = ("verbs", "modifiers")[part] if len(snapshot.parts) == 2 else f"part{part}"
        log_grid(
            rec, f"{path}/{name}", snapshot.successes[grid], snapshot.tries[grid], rows, columns
        )
        start += size


def log_grid(
    rec: rr.RecordingStream,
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
    rec.log(f"{path}/successes", rr.Tensor(list(successes), dim_names=["row", "choice"]))
    rec.log(f"{path}/tries", rr.Tensor(list(tries), dim_names=["row", "choice"]))
    if len(rows) * len(columns) > MAX_LABELLED_CELLS:
        return
    # One pixel per cell (rows down, choices across), labelled beside and inside.
    pixels = np.array(
        [
            [cell_colour(rate) if n else (50, 50, 50) for rate, n in zip(rrow, nrow, strict=True)]
            for rrow, nrow in zip(rates, tries, strict=True)
        ],
        dtype=np.uint8,
    )
    rec.log(f"{path}/heatmap", rr.Image(pixels))
    centres = [[j + 0.5, i + 0.5] for i in range(len(rows)) for j in range(len(columns))]
    values = [
        f"{rates[i][j]:.2f} ({tries[i][j]:g})"
        for i in range(len(rows))
        for j in range(len(columns))
    ]
    rec.log(f"{path}/values", rr.Points2D(centres, labels=values, radii=0.01))
    rec.log(
        f"{path}/axes",
        rr.Points2D(
            [[-0.6, i + 0.5] for i in range(len(rows))]
            + [[j + 0.5, -0.3] for j in range(len(columns))],
            labels=rows + columns,
            radii=0.01,
            colors=[(255, 255, 255)],
        ),
    )


def part_labels(snapshot: TableSnapshot, part: int, size: int) -> tuple[list[str], list[str]]:
    """Labels of one of a compositional robot's tables (0: verbs, 1: modifiers)."""
    names = [action_name(m) for m in range(size)] if part == 0 else [n for n, _ in MANNERS[:size]]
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


def table_labels(settings: GameSettings, snapshot: TableSnapshot) -> tuple[list[str], list[str]]:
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
