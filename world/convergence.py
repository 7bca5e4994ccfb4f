"""Convergence, defined once.

Let f be the last iteration with reinforcement 0 (0 if none) among the iterations looked at. The
convergence iteration is the smallest t > f such that every cue was presented at least once in
(f, t]. If there is none, the run did not converge. The paper's Table 1 converges at 13.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


def convergence_iteration(
    reinforcements: Sequence[int], cues: Sequence[int], *, n_cues: int, start: int = 0
) -> int | None:
    """Convergence over iterations start+1 .. start+len(reinforcements); returns an iteration
    number on that same scale (so relearning time is the result minus `start`)."""
    last_failure = 0
    for offset, reinforcement in enumerate(reinforcements, start=1):
        if reinforcement == 0:
            last_failure = offset
    unseen = set(range(n_cues))
    for offset in range(last_failure + 1, len(cues) + 1):
        unseen.discard(cues[offset - 1])
        if not unseen:
            return start + offset
    return None


def batched_convergence_iteration(
    reinforcements: npt.NDArray[np.bool_], cues: npt.NDArray[np.integer], *, n_cues: int
) -> npt.NDArray[np.int64]:
    """The same over arrays of shape (iterations, seeds); -1 where a seed did not converge.

    Iterations are numbered 1..iterations along the first axis.
    """
    iterations, _ = reinforcements.shape
    failed = ~reinforcements
    any_failure = failed.any(axis=0)
    last_failure = np.where(any_failure, iterations - np.argmax(failed[::-1], axis=0), 0)
    numbers = np.arange(1, iterations + 1)[:, None]
    after = numbers > last_failure[None, :]
    converged_at = np.zeros(reinforcements.shape[1], dtype=np.int64)
    seen_all = np.ones(reinforcements.shape[1], dtype=bool)
    for cue in range(n_cues):
        shown = (cues == cue) & after
        seen = shown.any(axis=0)
        first = np.argmax(shown, axis=0) + 1
        seen_all &= seen
        converged_at = np.maximum(converged_at, np.where(seen, first, 0))
    return np.where(seen_all, converged_at, -1).astype(np.int64)
