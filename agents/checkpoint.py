"""Crash-safe checkpoints of a robot's learner table.

Written to a temporary file in the same folder, flushed and fsynced, then renamed over the old
checkpoint and the folder fsynced: a process killed at any instant leaves either the old or the
new checkpoint, never a torn one (field notes: 40 of 40 SIGKILLs left a readable file this way,
writing in place was torn 39 times of 40). Loaded with allow_pickle=False.
"""

from __future__ import annotations

import logging
import os
import threading
from collections import Counter
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from agents.brains import Follower, Leader
from agents.learners import TableState
from agents.radio import RadioLink

log = logging.getLogger("talkbots.checkpoint")

TEMP_SUFFIX = ".tmp"
#: Every field of a TableState; a checkpoint without the newer ones (an older robot's) takes them
#: as zeros.
FIELDS = tuple(f.name for f in fields(TableState))


@dataclass(frozen=True)
class Checkpoint:
    """What a robot needs to take up a run: its tables (one, or a compositional robot's verb
    and modifier tables), the last iteration they learned from, and its counters (updates,
    decisions, the radio link's packet and word counts, whether the air was in a burst)."""

    learned_through: int
    states: tuple[TableState, ...]
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def state(self) -> TableState:
        return self.states[0]


def restore_into(
    saved: Checkpoint, brain: Leader | Follower, link: RadioLink | None, counters: Counter[str]
) -> bool:
    """Put a checkpoint's tables into a robot's brain, its link's state into its radio link
    and its counters into `counters`; False (nothing changed) if it does not fit the brain."""
    tables = brain.tables
    if len(saved.states) != len(tables) or any(
        s.successes.shape != t.successes.shape for s, t in zip(saved.states, tables, strict=False)
    ):
        return False
    for table, state in zip(tables, saved.states, strict=True):
        table.state = state
    restored = dict(saved.counters)
    if link is not None:
        link.in_burst = bool(restored.pop("link_in_burst", 0))
        for name in vars(link.stats):
            setattr(link.stats, name, restored.pop(f"link_{name}", 0))
    counters.update(restored)
    return True


def checkpoint_path(folder: Path, robot_id: str) -> Path:
    return folder / f"{robot_id}.npz"


def save_checkpoint(
    path: Path,
    *,
    learned_through: int,
    state: TableState | None = None,
    states: tuple[TableState, ...] = (),
    counters: dict[str, int] | None = None,
) -> None:
    tables = states or ((state,) if state is not None else ())
    if not tables:
        raise ValueError("a checkpoint needs at least one table")
    arrays: dict[str, np.ndarray] = {
        "learned_through": np.array(learned_through, dtype=np.int64),
        "tables": np.array(len(tables), dtype=np.int64),
    }
    for index, table in enumerate(tables):
        arrays |= _packed(index, table)
    names = sorted(counters or {})
    arrays["counter_names"] = np.array(names, dtype=np.str_)
    arrays["counter_values"] = np.array([(counters or {})[n] for n in names], dtype=np.int64)
    temporary = path.with_name(f".{path.name}.{os.getpid()}{TEMP_SUFFIX}")
    with temporary.open("wb") as file:
        np.savez(file, **arrays)  # type: ignore[arg-type]
        file.flush()
        os.fsync(file.fileno())
    os.replace(temporary, path)
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)
    finally:
        os.close(folder)


def _packed(index: int, table: TableState) -> dict[str, np.ndarray]:
    """A table's fields stacked by dtype and shape, one archive member per stack named
    `t<index>-<field>-<field>...`: each member of an npz costs about 30 us to write, and a
    robot of 32 writing twenty of them twice a second spent a tenth of its CPU on it."""
    stacks: dict[tuple[str, tuple[int, ...]], list[str]] = {}
    for name in FIELDS:
        value = getattr(table, name)
        stacks.setdefault((value.dtype.str, value.shape), []).append(name)
    return {
        "-".join((f"t{index}", *names)): np.stack([getattr(table, n) for n in names])
        for names in stacks.values()
    }


def load_checkpoint(path: Path) -> Checkpoint | None:
    """The checkpoint at path, or None if there is none."""
    if not path.exists():
        return None
    with np.load(path, allow_pickle=False) as saved:
        states = tuple(_saved_state(saved, i) for i in range(int(saved["tables"])))
        counters = {
            str(n): int(v)
            for n, v in zip(saved["counter_names"], saved["counter_values"], strict=True)
        }
        return Checkpoint(int(saved["learned_through"]), states, counters)


def _saved_state(saved: np.lib.npyio.NpzFile, table: int) -> TableState:
    members = _members(saved, table)
    tries = members["tries"].astype(np.float64)
    blank = TableState.zeros(rows=tries.shape[-2], choices=tries.shape[-1])
    kept = {
        name: members[name].astype(getattr(blank, name).dtype) for name in FIELDS if name in members
    }
    return replace(blank, **kept)


def _members(saved: np.lib.npyio.NpzFile, table: int) -> dict[str, np.ndarray]:
    """A table's fields by name: unstacked from `t<table>-...` members, or one member per field
    `<field>_<table>` (the layout of checkpoints written before 2026-12-17)."""
    fields_of: dict[str, np.ndarray] = {}
    for key in saved.files:
        head, *names = key.split("-")
        name, _, index = key.rpartition("_")
        if head == f"t{table}" and names:
            fields_of |= zip(names, saved[key], strict=True)
        elif index == str(table) and name in FIELDS:
            fields_of[name] = saved[key]
    return fields_of


def remove_orphans(folder: Path) -> list[Path]:
    """Delete temporary files a killed writer left behind; the ones removed."""
    orphans = sorted(folder.glob(f".*{TEMP_SUFFIX}")) if folder.exists() else []
    for orphan in orphans:
        orphan.unlink(missing_ok=True)
    return orphans


class CheckpointWriter:
    """Writes one robot's checkpoints from a thread of its own, the newest first: a robot that
    fsynced in the bus callback where it learned held its next decision up by 2-3 ms every
    `checkpoint_every` iterations (15% of a 3-robot troupe's rate). A checkpoint submitted while
    another is being written replaces any still waiting, so a slow disk costs checkpoints, never
    the game's pace. What a checkpoint holds is copied at submission: the tables learn on."""

    def __init__(self, *, where: str = "") -> None:
        self.where = where
        self.written = 0
        self.failed = 0
        self._waiting: tuple[Path, Checkpoint] | None = None
        self._writing = False
        self._changed = threading.Condition()
        self._thread: threading.Thread | None = None

    def submit(
        self,
        path: Path,
        *,
        learned_through: int,
        states: tuple[TableState, ...],
        counters: dict[str, int],
    ) -> None:
        copies = tuple(
            replace(state, **{name: getattr(state, name).copy() for name in FIELDS})
            for state in states
        )
        with self._changed:
            self._waiting = (path, Checkpoint(learned_through, copies, dict(counters)))
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._write_forever, name="checkpoint-writer", daemon=True
                )
                self._thread.start()
            self._changed.notify_all()

    def flush(self, timeout_secs: float) -> bool:
        """Wait until every submitted checkpoint is on disk; False if that took too long."""
        with self._changed:
            return self._changed.wait_for(
                lambda: self._waiting is None and not self._writing, timeout_secs
            )

    def _write_forever(self) -> None:
        while True:
            with self._changed:
                self._changed.wait_for(lambda: self._waiting is not None)
                job, self._waiting = self._waiting, None
                self._writing = True
            assert job is not None
            path, checkpoint = job
            try:
                save_checkpoint(
                    path,
                    learned_through=checkpoint.learned_through,
                    states=checkpoint.states,
                    counters=checkpoint.counters,
                )
                self.written += 1
            except OSError as error:
                self.failed += 1
                log.error("[%s] checkpoint %s not written: %s", self.where, path, error)
            finally:
                with self._changed:
                    self._writing = False
                    self._changed.notify_all()
