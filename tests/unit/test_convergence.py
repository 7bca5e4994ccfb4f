import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from world.convergence import (
    ConvergenceWatch,
    batched_convergence_iteration,
    convergence_iteration,
)


def test_no_failure_converges_once_every_cue_is_seen():
    assert convergence_iteration([1, 1, 1, 1], [0, 0, 1, 0], n_cues=2) == 3


def test_a_failure_at_the_end_means_not_converged():
    assert convergence_iteration([1, 1, 0], [0, 1, 0], n_cues=2) is None


def test_cue_unseen_after_the_last_failure_means_not_converged():
    assert convergence_iteration([0, 1, 1], [1, 0, 0], n_cues=2) is None


def test_start_offsets_the_iteration_numbers():
    assert convergence_iteration([0, 1, 1], [0, 1, 0], n_cues=2, start=100) == 103


@given(st.lists(st.tuples(st.booleans(), st.integers(0, 2)), min_size=1, max_size=40))
def test_batched_definition_equals_the_scalar_one(rows):
    reinforcements = [int(ok) for ok, _ in rows]
    cues = [cue for _, cue in rows]
    scalar = convergence_iteration(reinforcements, cues, n_cues=3)
    batched = batched_convergence_iteration(
        np.array(reinforcements, dtype=bool)[:, None], np.array(cues)[:, None], n_cues=3
    )
    assert batched[0] == (-1 if scalar is None else scalar)


@given(st.lists(st.tuples(st.booleans(), st.integers(0, 2), st.booleans()), max_size=40))
def test_the_watch_kept_up_iteration_by_iteration_equals_the_definition(rows):
    watch = ConvergenceWatch(n_cues=3)
    for seen in range(1, len(rows) + 1):
        ok, cue, clean = rows[seen - 1]
        watch.observe(seen, int(ok), cue, clean=clean)
        expected = convergence_iteration(
            [int(r[0]) for r in rows[:seen]],
            [r[1] for r in rows[:seen]],
            n_cues=3,
            clean=[r[2] for r in rows[:seen]],
        )
        assert watch.iteration == expected
