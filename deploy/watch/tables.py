"""The dashboard's view of learned tables: each robot's table (a compositional robot's two)
as a document of success rates labelled by cue, word and action, with the raw tensors."""

from __future__ import annotations

import numpy as np
import rerun as rr

from schemas.messages import TableSnapshot
from schemas.names import MANNERS, action_name
from schemas.settings import GameSettings

#: Wider tables list each row's best choices instead of a grid.
MAX_GRID_COLUMNS = 8
BEST_CHOICES = 3
#: Rows shown as text; the tensors hold them all.
MAX_ROWS = 32


def log_table(
    rec: rr.RecordingStream, settings: GameSettings, snapshot: TableSnapshot, *, tensors: bool
) -> None:
    """A robot's table(s) as tensors, and as one document of success rates at
    `tables/{robot}/cells`: text in the viewer's own colours reads on any screen, where an
    image with labels over it was the web viewer's slowest thing to draw (software rendering
    fell 10 s behind on three robots' tables). The tensors (`tensors`) are for reading a
    recording back: a live viewer gets them with the final tables only."""
    path = f"tables/{snapshot.robot}"
    heading = f"**{snapshot.robot}** after iteration {snapshot.iteration}: success rate (tries)"
    if not snapshot.parts:
        rows, columns = table_labels(settings, snapshot)
        if tensors:
            log_tensors(rec, path, snapshot.successes, snapshot.tries)
        text = table_markdown(snapshot.successes, snapshot.tries, rows, columns)
        log_document(rec, path, f"{heading}\n\n{text}")
        return
    # A compositional robot's tables: the verb table, then the modifier table.
    start, sections = 0, [heading]
    for part, size in enumerate(snapshot.parts):
        rows, columns = part_labels(snapshot, part, size)
        grid = slice(start, start + size)
        name = ("verbs", "modifiers")[part] if len(snapshot.parts) == 2 else f"part{part}"
        successes, tries = snapshot.successes[grid], snapshot.tries[grid]
        if tensors:
            log_tensors(rec, f"{path}/{name}", successes, tries)
        sections.append(f"### {name}\n\n{table_markdown(successes, tries, rows, columns)}")
        start += size
    log_document(rec, path, "\n\n".join(sections))


def log_tensors(
    rec: rr.RecordingStream,
    path: str,
    successes: tuple[tuple[float, ...], ...],
    tries: tuple[tuple[float, ...], ...],
) -> None:
    rec.log(f"{path}/successes", rr.Tensor(list(successes), dim_names=["row", "choice"]))
    rec.log(f"{path}/tries", rr.Tensor(list(tries), dim_names=["row", "choice"]))


def log_document(rec: rr.RecordingStream, path: str, text: str) -> None:
    rec.log(f"{path}/cells", rr.TextDocument(text, media_type="text/markdown"))


def _cell(success: float, tries: float, best: bool) -> str:
    text = f"{success / tries:.2f} ({tries:g})" if tries else "-"
    return f"{text}*" if best else text


def table_markdown(
    successes: tuple[tuple[float, ...], ...],
    tries: tuple[tuple[float, ...], ...],
    rows: list[str],
    columns: list[str],
) -> str:
    """Success rate (tries) per cell, each row's greedy choice starred, in a block of
    aligned text: a grid when the choices fit across, else each row's best choices. (A
    markdown table was as slow to draw in software as the image it replaced.)"""
    grid = len(columns) <= MAX_GRID_COLUMNS
    shown = min(len(rows), MAX_ROWS)
    cells: list[list[str]] = []
    for i in range(shown):
        rates = np.divide(successes[i], np.maximum(tries[i], 1))
        best = int(np.argmax(rates)) if any(tries[i]) else -1
        if grid:
            pairs = enumerate(zip(successes[i], tries[i], strict=True))
            cells.append([rows[i], *(_cell(s, n, j == best) for j, (s, n) in pairs)])
            continue
        ranked = [j for j in np.argsort(-rates, kind="stable")[:BEST_CHOICES] if tries[i][j]]
        listed = [f"{columns[j]} {_cell(successes[i][j], tries[i][j], j == best)}" for j in ranked]
        cells.append([rows[i], *(listed or ["nothing tried"])])
    if grid:
        cells.insert(0, ["", *columns])
    widths = [max(len(row[k]) for row in cells if k < len(row)) for k in range(len(cells[0]))]
    if not grid:
        widths = [widths[0]] + [0] * (max(len(row) for row in cells) - 1)
    lines = ["  ".join(cell.ljust(widths[k]) for k, cell in enumerate(row)) for row in cells]
    more = f"\n({len(rows) - shown} more rows in the tensors)" if shown < len(rows) else ""
    return "```\n" + "\n".join(line.rstrip() for line in lines) + "\n```" + more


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
