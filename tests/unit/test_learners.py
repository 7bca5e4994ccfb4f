import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.learners import (
    TableState,
    interval_upper_bound,
    interval_upper_bound_row,
    select_best,
    upper_bound_scalar,
)
from agents.rules import RULES, make_rule
from agents.table import TableLearner


@pytest.mark.parametrize(
    ("successes", "tries", "expected"), [(0, 1, 0.793), (1, 2, 0.905), (4, 5, 0.964)]
)
def test_wilson_bound_matches_hand_computed_values(successes, tries, expected):
    assert upper_bound_scalar(successes, tries, z=1.96, formula="wilson") == pytest.approx(
        expected, abs=5e-4
    )


def test_untried_choice_has_bound_one_in_both_forms():
    for formula in ("wilson", "printed"):
        assert upper_bound_scalar(0, 0, z=1.96, formula=formula) == 1.0


def test_all_success_ties_with_untried_under_wilson():
    bounds = interval_upper_bound(np.array([0.0, 7.0]), np.array([0.0, 7.0]), z=1.96)
    assert abs(bounds[0] - bounds[1]) < 1e-9


def test_printed_form_divides_by_one_plus_half_z_squared_over_n():
    # ub(0, 1) with denominator 1 + z^2/2: z^2 / (1 + z^2/2).
    z = 1.96
    assert upper_bound_scalar(0, 1, z=z, formula="printed") == pytest.approx(
        z * z / (1 + z * z / 2)
    )


@given(st.integers(0, 200), st.integers(1, 200))
def test_wilson_bound_lies_between_mean_and_one(successes, extra):
    tries = successes + extra
    bound = upper_bound_scalar(successes, tries, z=1.96, formula="wilson")
    assert successes / tries <= bound <= 1.0 + 1e-12


def test_select_best_spreads_ties_over_the_uniform():
    scores = np.array([0.5, 1.0, 1.0 - 1e-12, 0.2])
    picks = {int(select_best(scores, u)) for u in np.linspace(0, 0.999, 50)}
    assert picks == {1, 2}


def test_select_best_prefers_the_preference_among_ties():
    scores = np.array([1.0, 1.0, 1.0])
    preference = np.array([0.0, 3.0, 0.0])
    assert {int(select_best(scores, u, preference)) for u in (0.0, 0.5, 0.99)} == {1}


def test_select_best_works_row_wise_on_batches():
    scores = np.array([[0.1, 0.9], [0.9, 0.1]])
    assert select_best(scores, np.array([0.3, 0.3])).tolist() == [1, 0]


@pytest.mark.parametrize("name", sorted(RULES))
def test_every_learner_settles_on_the_only_rewarded_choice(name):
    learner = TableLearner(make_rule(name), rows=1, choices=4)
    rng = np.random.default_rng(0)
    chosen = []
    for _ in range(300):
        choice = learner.choose(0, rng.random(learner.noise_width))
        learner.update(0, choice, int(choice == 2))
        chosen.append(choice)
    assert chosen[-50:].count(2) >= 40


def test_unknown_learner_is_refused_with_the_known_ones():
    with pytest.raises(ValueError, match="unknown learner 'nope' \\(known: ie, "):
        make_rule("nope")


def test_sweep_enumerates_without_repeats_until_a_success():
    learner = TableLearner(make_rule("sweep"), rows=1, choices=5)
    seen = []
    for _ in range(5):
        choice = learner.choose(0, np.array([0.0]))
        seen.append(choice)
        learner.update(0, choice, 0)
    assert sorted(seen) == [0, 1, 2, 3, 4]


def test_forgetting_fades_counters():
    learner = TableLearner(make_rule("ie-forget", forgetting=0.5), rows=1, choices=2)
    learner.update(0, 0, 1)
    learner.update(0, 1, 0)
    assert learner.successes[0].tolist() == [0.5, 0.0]
    assert learner.tries[0].tolist() == [0.5, 1.0]


counters = st.lists(
    st.tuples(st.integers(0, 40), st.integers(0, 40), st.sampled_from([1.0, 0.8, 0.3])),
    min_size=1,
    max_size=12,
)


@given(
    row=counters,
    z=st.sampled_from([1.0, 1.96, 2.58]),
    formula=st.sampled_from(["wilson", "printed"]),
    name=st.sampled_from(["ie", "ie-stay", "ie-forget"]),
    tie_uniform=st.floats(0.0, 1.0, exclude_max=True),
)
def test_a_row_decided_in_plain_floats_is_the_choice_numpy_makes(
    row, z, formula, name, tie_uniform
):
    # Faded counters (ie-forget) are fractions; some rows tie at bound 1 (untried, all-success).
    tries = [float(n + x) * fade for x, n, fade in row]
    successes = [float(x) * fade for x, _, fade in row]
    rule = make_rule(name, z=z, formula=formula)
    state = TableState.zeros(rows=1, choices=len(row))
    state.successes[0], state.tries[0] = successes, tries
    noise = np.array([tie_uniform])
    assert rule.choose_row(successes, tries, [tie_uniform]) == int(rule.choose(state, (0,), noise))
    assert interval_upper_bound_row(successes, tries, z=z, formula=formula) == list(
        interval_upper_bound(np.array(successes), np.array(tries), z=z, formula=formula)
    )


updates = st.lists(
    st.tuples(st.integers(0, 2), st.integers(0, 3), st.sampled_from([0, 1])), max_size=40
)


@given(steps=updates, name=st.sampled_from(["ie", "ie-stay", "ie-forget"]))
def test_a_table_kept_in_lists_learns_what_the_arrays_learn(steps, name):
    rule = make_rule(name, forgetting=0.7) if name == "ie-forget" else make_rule(name)
    assert rule.plays_rows
    in_lists = TableLearner(rule, rows=3, choices=4)
    in_arrays = TableState.zeros(rows=3, choices=4)
    for row, choice, reinforcement in steps:
        in_lists.update(row, choice, reinforcement)
        rule.update(in_arrays, (row,), np.int64(choice), np.float64(reinforcement))
    assert np.array_equal(in_lists.successes, in_arrays.successes)
    assert np.array_equal(in_lists.tries, in_arrays.tries)
    assert in_lists.row(1) == (in_arrays.successes[1].tolist(), in_arrays.tries[1].tolist())


def test_a_restored_state_replaces_the_lists_and_later_updates_reach_the_arrays():
    learner = TableLearner(make_rule("ie"), rows=2, choices=2)
    learner.update(0, 1, 1)
    saved = TableState.zeros(rows=2, choices=2)
    saved.tries[1] = [3.0, 4.0]
    learner.state = saved
    assert learner.row(0) == ([0.0, 0.0], [0.0, 0.0]) and learner.row(1)[1] == [3.0, 4.0]
    learner.update(1, 0, 1)
    assert learner.state is saved and saved.tries[1].tolist() == [4.0, 4.0]
    assert saved.successes[1].tolist() == [1.0, 0.0]
