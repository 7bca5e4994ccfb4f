"""Learners: tables of inputs x choices, and rules that pick a choice and learn from reinforcement.

Every rule is written once over numpy arrays of any leading shape, so the scalar engine (one row
of one robot) and the batched engine (one row per seed) run the very same arithmetic. A rule sees
only what its robot sees: its input row, its own choice and the task-based reinforcement.
Randomness arrives as uniforms in [0, 1), one block per decision; rules never draw their own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Bounds this close are the same bound: an all-success choice has upper bound exactly 1 in exact
#: arithmetic, and must tie with an untried choice rather than win or lose by rounding.
TIE_TOLERANCE = 1e-9

Formula = Literal["wilson", "printed"]


def interval_upper_bound(
    successes: FloatArray, tries: FloatArray, *, z: float, formula: Formula = "wilson"
) -> FloatArray:
    """Kaelbling's interval-estimation bound ub(x, n) of the paper's Figure 1.

    `wilson` divides by 1 + z^2/n (the Wilson score bound Kaelbling's method uses); `printed`
    divides by 1 + z^2/(2n), as the paper prints it. With n = 0 the bound is 1, its limit.
    """
    if np.ndim(tries) == 0:  # one cell: the arithmetic below works in place on arrays
        one = interval_upper_bound(
            np.reshape(successes, 1), np.reshape(tries, 1), z=z, formula=formula
        )
        return one.reshape(())
    # Operation for operation the arithmetic of interval_upper_bound_row, written in place:
    # the batched engine spends much of its time here, most of it allocating temporaries.
    with np.errstate(divide="ignore", invalid="ignore"):
        p = successes / tries
        z2_over_n = (z * z) / tries
        spread = np.sqrt(tries)
        np.divide(z, spread, out=spread)
        variance = 1.0 - p
        variance *= p
        variance += z2_over_n / 4.0
        spread *= np.sqrt(variance, out=variance)
        bound = z2_over_n / 2.0
        bound += p
        bound += spread
        denominator = z2_over_n if formula == "wilson" else z2_over_n / 2.0
        denominator += 1.0
        bound /= denominator
    return np.where(tries > 0, bound, 1.0)


def interval_upper_bound_row(
    successes: list[float], tries: list[float], *, z: float, formula: Formula = "wilson"
) -> list[float]:
    """interval_upper_bound for one row of plain floats, operation for operation the same
    IEEE arithmetic (+ - * / and sqrt are correctly rounded in numpy and in math alike)."""
    bounds = []
    for x, n in zip(successes, tries, strict=True):
        if n > 0:
            p = x / n
            z2_over_n = (z * z) / n
            spread = (z / math.sqrt(n)) * math.sqrt(p * (1.0 - p) + z2_over_n / 4.0)
            denominator = 1.0 + (z2_over_n if formula == "wilson" else z2_over_n / 2.0)
            bounds.append((p + z2_over_n / 2.0 + spread) / denominator)
        else:
            bounds.append(1.0)
    return bounds


def select_best_row(
    scores: list[float], tie_uniform: float, preference: list[float] | None = None
) -> int:
    """select_best for one row of plain floats: the same choice."""
    best = max(scores)
    tied = [i for i, score in enumerate(scores) if score >= best - TIE_TOLERANCE]
    if preference is not None:
        most = max(preference[i] for i in tied)
        tied = [i for i in tied if preference[i] >= most]
    return tied[min(math.floor(tie_uniform * len(tied)), len(tied) - 1)]


#: Up to this many choices, select_best works column by column: numpy reduces a long axis of
#: seeds many times faster than many short rows of choices (10,000 seeds x 2 choices: 3x).
COLUMNWISE_UP_TO = 16


def select_best(
    scores: FloatArray, tie_uniform: FloatArray | float, preference: FloatArray | None = None
) -> IntArray:
    """Index of the best score along the last axis; ties broken uniformly by `tie_uniform`.

    Scores within TIE_TOLERANCE of the best tie. `preference`, when given, narrows the ties to
    those with the largest preference before the random draw.
    """
    if scores.shape[-1] <= COLUMNWISE_UP_TO:
        return _select_best_by_column(scores, tie_uniform, preference)
    best = np.max(scores, axis=-1, keepdims=True)
    tied = scores >= best - TIE_TOLERANCE
    if preference is not None:
        preferred = np.where(tied, preference, -np.inf)
        tied &= preferred >= np.max(preferred, axis=-1, keepdims=True)
    count = np.sum(tied, axis=-1)
    pick = np.minimum(np.floor(np.asarray(tie_uniform) * count).astype(np.int64), count - 1)
    running = np.cumsum(tied, axis=-1)
    chosen: IntArray = np.argmax(running > pick[..., None], axis=-1).astype(np.int64)
    return chosen


def _select_best_by_column(
    scores: FloatArray, tie_uniform: FloatArray | float, preference: FloatArray | None
) -> IntArray:
    columns = [scores[..., j] for j in range(scores.shape[-1])]
    best = columns[0]
    for column in columns[1:]:
        best = np.maximum(best, column)
    tied = [column >= best - TIE_TOLERANCE for column in columns]
    if preference is not None:
        preferred = [np.where(t, preference[..., j], -np.inf) for j, t in enumerate(tied)]
        most = preferred[0]
        for column in preferred[1:]:
            most = np.maximum(most, column)
        tied = [t & (p >= most) for t, p in zip(tied, preferred, strict=True)]
    count = np.zeros(np.shape(best), dtype=np.int64)
    for t in tied:
        count += t
    pick = np.minimum(np.floor(np.asarray(tie_uniform) * count).astype(np.int64), count - 1)
    chosen = np.zeros(np.shape(best), dtype=np.int64)
    running = np.zeros_like(chosen)
    for t in tied[:-1]:
        # The choice is the first column whose running count of ties passes pick: count the
        # columns before it.
        running += t
        chosen += running <= pick
    return chosen


@dataclass
class TableState:
    """A learner's counters, for one robot (rows, choices) or a batch (seeds, rows, choices).

    successes, tries: float64, shape (..., rows, choices); float so that fading counters
    (ie-forget) share the representation. The enumerating learners (agents/enumerators.py) keep
    more, shape (..., rows) unless said: current, the choice a row holds; strikes, its failures
    since; phase, searching, holding or relearning; visited (..., rows, choices), what this
    pass of the search (or this relearning) has tried; succeeded_at and broken_at, the robot's
    number of updates when the row last succeeded and when its held choice last failed.
    """

    successes: FloatArray
    tries: FloatArray
    current: IntArray
    strikes: IntArray
    phase: IntArray
    visited: npt.NDArray[np.bool_]
    succeeded_at: IntArray
    broken_at: IntArray

    @classmethod
    def zeros(cls, *leading: int, rows: int, choices: int) -> TableState:
        cells, per_row = (*leading, rows, choices), (*leading, rows)
        return cls(
            successes=np.zeros(cells, dtype=np.float64),
            tries=np.zeros(cells, dtype=np.float64),
            current=np.zeros(per_row, dtype=np.int64),
            strikes=np.zeros(per_row, dtype=np.int64),
            phase=np.zeros(per_row, dtype=np.int64),
            visited=np.zeros(cells, dtype=np.bool_),
            succeeded_at=np.zeros(per_row, dtype=np.int64),
            broken_at=np.zeros(per_row, dtype=np.int64),
        )

    @property
    def choices(self) -> int:
        return int(self.tries.shape[-1])

    @property
    def rows(self) -> int:
        return int(self.tries.shape[-2])


Index = tuple[Any, ...]


@dataclass(frozen=True)
class Rule:
    """How one learner picks a choice in a row and learns from reinforcement.

    `index` selects rows: (row,) for one robot, (seed_indices, rows) for a batch. `noise` has
    shape (..., noise_width(choices)); its last column breaks ties.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    #: Whether choose_row and update_row make this rule's choices and updates for one row of
    #: plain floats: then a robot's table keeps its counters in lists (TableLearner).
    plays_rows: ClassVar[bool] = False

    def noise_width(self, choices: int) -> int:
        return 1

    def scores(self, successes: FloatArray, tries: FloatArray, noise: FloatArray) -> FloatArray:
        raise NotImplementedError

    def preference(self, successes: FloatArray, tries: FloatArray) -> FloatArray | None:
        return None

    def choose(self, state: TableState, index: Index, noise: FloatArray) -> IntArray:
        successes, tries = rows_of(state.successes, index), rows_of(state.tries, index)
        return select_best(
            self.scores(successes, tries, noise), noise[..., -1], self.preference(successes, tries)
        )

    def choose_row(
        self, successes: list[float], tries: list[float], noise: list[float]
    ) -> int | None:
        """The choice `choose` makes, for one row of plain floats, or None if this rule has
        no such version. A robot decides one row at a time, where numpy's cost per call
        outweighs the arithmetic (12% of a 3-robot troupe's rate)."""
        return None

    def decay(self) -> float:
        """Factor applied to a row's counters before each update (1: remember everything)."""
        return 1.0

    def update(
        self, state: TableState, index: Index, choice: IntArray, reinforcement: FloatArray
    ) -> None:
        decay = self.decay()
        if decay != 1.0:
            state.successes[index] *= decay
            state.tries[index] *= decay
        add_to_cells(state.successes, index, choice, reinforcement)
        add_to_cells(state.tries, index, choice, 1.0)

    def update_row(
        self, successes: list[float], tries: list[float], choice: int, reinforcement: float
    ) -> None:
        """`update` for one row of plain floats, in place: the same IEEE arithmetic."""
        decay = self.decay()
        if decay != 1.0:
            successes[:] = [x * decay for x in successes]
            tries[:] = [n * decay for n in tries]
        successes[choice] += reinforcement
        tries[choice] += 1.0


def _batch_rows(table: np.ndarray, index: Index) -> npt.NDArray[np.intp] | None:
    """For a batch's index (seed indices, rows) into a C-contiguous (seeds, rows, ...) table,
    the rows' positions in the table flattened to (seeds * rows, ...); None otherwise. numpy's
    indexing with two index arrays is 5-8x slower than a take along one axis."""
    if len(index) != 2 or not isinstance(index[0], np.ndarray) or not table.flags.c_contiguous:
        return None
    seeds, rows = index
    flat: npt.NDArray[np.intp] = seeds * table.shape[1] + rows
    return flat


def rows_of(table: np.ndarray, index: Index) -> np.ndarray:
    """table[index]: one robot's row, or one row per seed of a batch."""
    flat = _batch_rows(table, index)
    if flat is None:
        return table[index]
    return np.take(table.reshape(-1, *table.shape[2:]), flat, axis=0)


def add_to_cells(table: FloatArray, index: Index, choice: IntArray, value: Any) -> None:
    """table[(*index, choice)] += value (seeds are distinct: no cell is hit twice)."""
    flat = _batch_rows(table, index)
    if flat is None:
        table[(*index, choice)] += value
        return
    cells = table.reshape(-1)
    cells[flat * table.shape[-1] + choice] += value


@dataclass(frozen=True)
class IntervalEstimation(Rule):
    name: ClassVar[str] = "ie"
    plays_rows: ClassVar[bool] = True
    #: Whether ties go to the choice that has succeeded most (the preference, as a flag).
    wins_stay: ClassVar[bool] = False
    summary: ClassVar[str] = "Kaelbling's interval estimation, the paper's Figure 1"
    z: float = 1.96
    formula: Formula = "wilson"

    def scores(self, successes: FloatArray, tries: FloatArray, noise: FloatArray) -> FloatArray:
        return interval_upper_bound(successes, tries, z=self.z, formula=self.formula)

    def choose_row(
        self, successes: list[float], tries: list[float], noise: list[float]
    ) -> int | None:
        bounds = interval_upper_bound_row(successes, tries, z=self.z, formula=self.formula)
        return select_best_row(bounds, noise[-1], successes if self.wins_stay else None)


@dataclass(frozen=True)
class WinStayIntervalEstimation(IntervalEstimation):
    """IE whose ties go to the choice that has succeeded most.

    Under the Wilson bound a choice that always succeeded ties with every untried one (both have
    bound 1), so plain IE keeps wandering away from what works until each alternative has failed
    once. Preferring proven successes among the ties stops that search as soon as one works.
    """

    name: ClassVar[str] = "ie-stay"
    wins_stay: ClassVar[bool] = True
    summary: ClassVar[str] = "IE, ties go to the most successful choice (ours: win-stay)"

    def preference(self, successes: FloatArray, tries: FloatArray) -> FloatArray | None:
        return successes


@dataclass(frozen=True)
class ForgettingIntervalEstimation(WinStayIntervalEstimation):
    """Win-stay IE whose counters fade, so an entrenched habit yields quickly to a changed task."""

    name: ClassVar[str] = "ie-forget"
    summary: ClassVar[str] = "win-stay IE with fading counters, for fast relearning (ours)"
    forgetting: float = 0.8

    def decay(self) -> float:
        return self.forgetting


@dataclass(frozen=True)
class UCB1(Rule):
    name: ClassVar[str] = "ucb1"
    summary: ClassVar[str] = "UCB1 (Auer et al. 2002): mean + sqrt(c ln N / n)"
    exploration: float = 2.0

    def scores(self, successes: FloatArray, tries: FloatArray, noise: FloatArray) -> FloatArray:
        total = np.sum(tries, axis=-1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            bonus = np.sqrt(self.exploration * np.log(np.maximum(total, 1.0)) / tries)
            score = successes / tries + bonus
        return np.where(tries > 0, score, np.inf)


@dataclass(frozen=True)
class ThompsonSampling(Rule):
    name: ClassVar[str] = "thompson"
    summary: ClassVar[str] = "Thompson sampling from Beta(1 + x, 1 + n - x) posteriors"

    def noise_width(self, choices: int) -> int:
        return choices + 1

    def scores(self, successes: FloatArray, tries: FloatArray, noise: FloatArray) -> FloatArray:
        # Inverse-CDF sampling keeps the draw a pure function of the passed-in uniform.
        from scipy.special import betaincinv

        width = successes.shape[-1]
        samples: FloatArray = betaincinv(
            1.0 + successes, 1.0 + tries - successes, noise[..., :width]
        )
        return samples


def upper_bound_scalar(successes: float, tries: float, *, z: float, formula: Formula) -> float:
    """ub(x, n) for one pair of counters, for reports and hand checks."""
    return float(interval_upper_bound(np.array(successes), np.array(tries), z=z, formula=formula))
