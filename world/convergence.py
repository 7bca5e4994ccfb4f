"""Convergence, defined once.

Let f be the last iteration with reinforcement 0 (0 if none) among the iterations looked at. The
convergence iteration is the smallest t > f such that every cue was presented at least once in
(f, t]. If there is none, the run did not converge. The paper's Table 1 converges at 13.

With radio faults, only iterations with a clean radio count: every follower decoded the word the
leader said. A failure because a word was lost or corrupted is the radio's, not the language's,
and a cue presented while the radio failed shows nothing about the language. Without faults every
iteration is clean and this is the definition above.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from schemas.settings import GameSettings


class ConvergenceWatch:
    """convergence_iteration of the iterations seen so far, kept up as they come (a live
    dashboard asked it of the whole history every frame: a cost growing with the run), by
    their own numbers (a dashboard that joins late sees a run from its middle)."""

    def __init__(self, *, n_cues: int) -> None:
        self.n_cues = n_cues
        self.iteration: int | None = None
        self._unseen = set(range(n_cues))

    def observe(self, iteration: int, reinforcement: int, cue: int, *, clean: bool = True) -> None:
        if not clean:
            return
        if reinforcement == 0:
            self.iteration, self._unseen = None, set(range(self.n_cues))
            return
        self._unseen.discard(cue)
        if not self._unseen and self.iteration is None:
            self.iteration = iteration


def convergence_iteration(
    reinforcements: Sequence[int],
    cues: Sequence[int],
    *,
    n_cues: int,
    start: int = 0,
    clean: Sequence[bool] | None = None,
    never_cued: frozenset[int] = frozenset(),
) -> int | None:
    """Convergence over iterations start+1 .. start+len(reinforcements); returns an iteration
    number on that same scale (so relearning time is the result minus `start`). Cues held out
    of learning (never_cued) are not waited for."""
    counts = clean if clean is not None else [True] * len(reinforcements)
    last_failure = 0
    for offset, (reinforcement, counted) in enumerate(zip(reinforcements, counts, strict=True), 1):
        if reinforcement == 0 and counted:
            last_failure = offset
    unseen = set(range(n_cues)) - never_cued
    for offset in range(last_failure + 1, len(cues) + 1):
        if counts[offset - 1]:
            unseen.discard(cues[offset - 1])
        if not unseen:
            return start + offset
    return None


def batched_convergence_iteration(
    reinforcements: npt.NDArray[np.bool_],
    cues: npt.NDArray[np.integer],
    *,
    n_cues: int,
    clean: npt.NDArray[np.bool_] | None = None,
    never_cued: frozenset[int] = frozenset(),
) -> npt.NDArray[np.int64]:
    """The same over arrays of shape (iterations, seeds); -1 where a seed did not converge.

    Iterations are numbered 1..iterations along the first axis.
    """
    iterations, seeds = reinforcements.shape
    counted = np.ones_like(reinforcements) if clean is None else clean
    failed = ~reinforcements & counted
    any_failure = failed.any(axis=0)
    last_failure = np.where(any_failure, iterations - np.argmax(failed[::-1], axis=0), 0)
    numbers = np.arange(1, iterations + 1)[:, None]
    after = (numbers > last_failure[None, :]) & counted
    converged_at = np.zeros(seeds, dtype=np.int64)
    seen_all = np.ones(seeds, dtype=bool)
    for cue in sorted(set(range(n_cues)) - never_cued):
        shown = (cues == cue) & after
        seen = shown.any(axis=0)
        first = np.argmax(shown, axis=0) + 1
        seen_all &= seen
        converged_at = np.maximum(converged_at, np.where(seen, first, 0))
    return np.where(seen_all, converged_at, -1).astype(np.int64)


def batched_learning_and_relearning(
    settings: GameSettings,
    reinforcements: npt.NDArray[np.bool_],
    cues: npt.NDArray[np.integer],
    *,
    clean: npt.NDArray[np.bool_] | None = None,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64] | None]:
    """Per seed, convergence on the first task and (after a task change) iterations from the
    change to convergence on the new one; -1 where a seed did not."""
    change = settings.task_change_at
    never = frozenset(settings.held_out_cues)
    first = slice(0, change or len(reinforcements))

    def converged(part: slice) -> npt.NDArray[np.int64]:
        return batched_convergence_iteration(
            reinforcements[part],
            cues[part],
            n_cues=settings.n_cues,
            clean=None if clean is None else clean[part],
            never_cued=never,
        )

    return converged(first), None if change is None else converged(slice(change, None))


def batched_relapses(
    reinforcements: npt.NDArray[np.bool_],
    cues: npt.NDArray[np.integer],
    *,
    n_cues: int,
    clean: npt.NDArray[np.bool_] | None = None,
    never_cued: frozenset[int] = frozenset(),
) -> npt.NDArray[np.int64]:
    """Per seed, the failures after it first converged: the first iteration by which every
    cue had been presented since the last failure before it. A learner that holds the language
    it learned, while the task stays put, relapses 0 times. Shapes (iterations, seeds)."""
    iterations, seeds = reinforcements.shape
    counted = np.ones_like(reinforcements) if clean is None else clean
    failed = ~reinforcements & counted
    numbers = np.arange(1, iterations + 1)[:, None]
    last_failure = np.maximum.accumulate(np.where(failed, numbers, 0), axis=0)
    least_recent = np.full((iterations, seeds), iterations + 1, dtype=np.int64)
    for cue in sorted(set(range(n_cues)) - never_cued):
        shown = (cues == cue) & counted
        least_recent = np.minimum(
            least_recent, np.maximum.accumulate(np.where(shown, numbers, 0), axis=0)
        )
    converged = least_recent > last_failure
    ever = converged.any(axis=0)
    first = np.where(ever, np.argmax(converged, axis=0), iterations)
    after = np.arange(iterations)[:, None] > first[None, :]
    relapses: npt.NDArray[np.int64] = np.sum(failed & after, axis=0).astype(np.int64)
    return relapses
