"""One robot's table: its counters under one learning rule, what a robot process holds."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import cast

import numpy as np

from agents.learners import FloatArray, IntArray, Rule, TableState


class TableLearner:
    """One robot's table of inputs x choices under one rule: what a robot process holds.

    Under a rule that plays rows (`Rule.plays_rows`) the counters live in plain lists, row by
    row: a robot touches one row of a few cells a decision, and numpy's machinery per call
    cost a troupe follower more than the arithmetic (about 8% of its CPU with 32 robots,
    docs/benchmarks.md). `state` hands out the numpy arrays (brought up to date when asked:
    checkpoints, snapshots, reports) and takes new ones (a restored checkpoint); change a
    table through `update` or by setting `state`, not through the arrays handed out.
    """

    def __init__(self, rule: Rule, *, rows: int, choices: int) -> None:
        self.rule = rule
        self._state = TableState.zeros(rows=rows, choices=choices)
        self._rows = _RowCounters.of(self._state) if rule.plays_rows else None
        #: Uniforms a decision takes: asked at every decision, and the rule's answer never
        #: changes for a table's shape (a restored state has the same shape).
        self.noise_width = rule.noise_width(choices)

    @property
    def state(self) -> TableState:
        if self._rows is not None:
            self._rows.write_into(self._state)
        return self._state

    @state.setter
    def state(self, state: TableState) -> None:
        self._state = state
        if self._rows is not None:
            self._rows = _RowCounters.of(state)

    @property
    def successes(self) -> FloatArray:
        return self.state.successes

    @property
    def tries(self) -> FloatArray:
        return self.state.tries

    def row(self, row: int) -> tuple[list[float], list[float]]:
        """One row's successes and tries, as plain floats (a copy)."""
        successes, tries = self._row_floats(row)
        return list(successes), list(tries)

    def _row_floats(self, row: int) -> tuple[list[float], list[float]]:
        """One row's counters as plain floats: the lists themselves where the table keeps them."""
        if self._rows is not None:
            return self._rows.successes[row], self._rows.tries[row]
        return self._state.successes[row].tolist(), self._state.tries[row].tolist()

    def choose(self, row: int, noise: FloatArray | list[float]) -> int:
        values = noise if isinstance(noise, list) else noise.tolist()
        chosen = self.rule.choose_row(*self._row_floats(row), values)
        if chosen is None:
            return int(self.rule.choose(self.state, (row,), np.asarray(noise, dtype=np.float64)))
        return chosen

    def update(self, row: int, choice: int, reinforcement: int) -> None:
        rows = self._rows
        if rows is not None:
            self.rule.update_row(rows.successes[row], rows.tries[row], choice, reinforcement)
            rows.changed = True
            return
        # numpy scalars, not 0-d arrays: the rules' arithmetic reads one cell by basic indexing,
        # where a 0-d array index takes numpy's fancy indexing (3.7 against 5.2 us an update).
        self.rule.update(
            self._state,
            (row,),
            cast(IntArray, np.int64(choice)),
            cast(FloatArray, np.float64(reinforcement)),
        )

    def table_bytes(self) -> int:
        return sum(int(getattr(self.state, f.name).nbytes) for f in fields(self.state))


@dataclass
class _RowCounters:
    """A table's successes and tries as lists of rows of plain floats, and whether they
    changed since they were last written into the arrays."""

    successes: list[list[float]]
    tries: list[list[float]]
    changed: bool = False

    @classmethod
    def of(cls, state: TableState) -> _RowCounters:
        return cls(state.successes.tolist(), state.tries.tolist())

    def write_into(self, state: TableState) -> None:
        if self.changed:
            # Cleared first: an update made while the arrays are written marks them again.
            self.changed = False
            state.successes[...] = self.successes
            state.tries[...] = self.tries
