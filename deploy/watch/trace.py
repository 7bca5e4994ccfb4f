"""How a run is shown to a person: the paper's Table 1 and the learned lexicon."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rich.console import Console
from rich.table import Table

from schemas.names import action_name, word_name
from schemas.runfiles import IterationRecord
from schemas.settings import GameSettings

#: Longer runs show their first rows up to convergence, then one line for the rest.
MAX_TRACE_ROWS = 60


def trace_table(
    settings: GameSettings, records: Sequence[IterationRecord], convergence: int | None
) -> Table:
    followers = settings.robots - 1
    table = Table()
    table.add_column("#", justify="right", no_wrap=True)
    table.add_column("appropriate action", no_wrap=True)
    table.add_column("leader's action", no_wrap=True)
    table.add_column("signal", no_wrap=True)
    table.add_column("follower's action" if followers == 1 else "followers' actions", no_wrap=True)
    table.add_column("reinforcement", justify="center", no_wrap=True)
    shown_until = len(records)
    if len(records) > MAX_TRACE_ROWS:
        shown_until = min(len(records), max(convergence or MAX_TRACE_ROWS, 1))
        shown_until = min(shown_until, MAX_TRACE_ROWS)
    for record in records[:shown_until]:
        appropriate = settings.task_at(record.iteration).appropriate[record.cue]
        table.add_row(
            str(record.iteration),
            " / ".join(action_name(a) for a in appropriate),
            action_name(record.leader_action),
            word_name(record.word, settings.n_words),
            " / ".join(action_name(a) for a in record.follower_actions),
            "+" if record.reinforcement else "−",
        )
    rest = records[shown_until:]
    if rest:
        positives = sum(r.reinforcement for r in rest)
        table.add_row(
            f"{rest[0].iteration}-{rest[-1].iteration}",
            f"({len(rest)} more iterations)",
            "",
            "",
            "",
            f"{positives} +, {len(rest) - positives} −",
        )
    return table


def lexicon_tables(lexicon: dict[str, Any]) -> list[tuple[str, Table]]:
    leader = Table()
    # The compositional scenario names each cue by its meaning and marks the held-out ones.
    named = any("meaning" in row for row in lexicon["leader"])
    for column in ("cue", *(["meaning"] if named else []), "action", "word"):
        leader.add_column(column)
    for row in lexicon["leader"]:
        meaning = [row.get("meaning", "") + (" (held out)" if row.get("held_out") else "")]
        leader.add_row(
            str(row["cue"]),
            *(meaning if named else []),
            row["action"] or "(none yet)",
            row["word"] or "",
        )
    tables = [("Leader: cue -> action and word", leader)]
    for robot_id, rows in lexicon["followers"].items():
        follower = Table()
        with_context = any("context" in row for row in rows)
        if with_context:
            follower.add_column("context")
        follower.add_column("word")
        follower.add_column("action")
        for row in rows:
            cells = [row["word"], row["action"] or "(none yet)"]
            follower.add_row(*([row["context"]] if with_context else []), *cells)
        title = f"Follower {robot_id}: " + ("(context, word)" if with_context else "word")
        tables.append((f"{title} -> action", follower))
    return tables


def lexicon_sentences(rows: list[dict[str, Any]]) -> list[str]:
    """A context-dependent lexicon in words: "word low in the dark: spin; in the light: ..."."""
    by_word: dict[str, list[str]] = {}
    for row in rows:
        if "context" in row and row["action"] is not None and row["word"] != "(silence)":
            by_word.setdefault(row["word"], []).append(f"{row['context']}: {row['action']}")
    return [f"word {word} " + "; ".join(meanings) for word, meanings in by_word.items()]


def print_run(
    console: Console,
    settings: GameSettings,
    records: Sequence[IterationRecord],
    *,
    convergence: int | None,
    relearning: int | None,
    lexicon: dict[str, Any],
) -> None:
    console.print("The run, as the paper's Table 1")
    console.print(trace_table(settings, records, convergence))
    if convergence is None:
        console.print(
            f"Did not converge within {settings.task_change_at or len(records)} iterations."
        )
    else:
        console.print(f"Converged at iteration {convergence}.")
    if settings.task_change_at is not None:
        if relearning is None:
            console.print(f"Task changed after iteration {settings.task_change_at}; not relearned.")
        else:
            console.print(
                f"Task changed after iteration {settings.task_change_at}; relearned in "
                f"{relearning} iterations."
            )
    print_lexicon(console, lexicon)


def print_lexicon(console: Console, lexicon: dict[str, Any]) -> None:
    """The learned language as tables, then each follower's words as sentences."""
    for title, table in lexicon_tables(lexicon):
        console.print(title)
        console.print(table)
    for robot_id, rows in lexicon["followers"].items():
        for sentence in lexicon_sentences(rows):
            console.print(f"{robot_id}: {sentence}")
