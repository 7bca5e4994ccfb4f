"""The paper's Table 1, replayed through our interval estimation and reinforcement."""

import numpy as np
import pytest

from agents.learners import TIE_TOLERANCE, IntervalEstimation
from agents.table import TableLearner
from schemas.task import Task
from world.convergence import convergence_iteration
from world.task import task_reinforcement

SPIN, STRAIGHT = 0, 1
LOW, HIGH = 0, 1
BOTH_SPIN, BOTH_STRAIGHT = 0, 1  # the cues drawn as ○○ and ↑↑
PAPER_TASK = Task(appropriate=((SPIN, SPIN), (STRAIGHT, STRAIGHT)))

# (cue, leader action, signal, follower action, reinforcement) for rows 1..13
TABLE_1 = [
    (BOTH_STRAIGHT, SPIN, LOW, SPIN, 0),
    (BOTH_SPIN, SPIN, LOW, STRAIGHT, 0),
    (BOTH_STRAIGHT, STRAIGHT, HIGH, SPIN, 0),
    (BOTH_SPIN, STRAIGHT, HIGH, STRAIGHT, 0),
    (BOTH_SPIN, SPIN, LOW, SPIN, 1),
    (BOTH_STRAIGHT, STRAIGHT, HIGH, SPIN, 0),
    (BOTH_SPIN, SPIN, LOW, SPIN, 1),
    (BOTH_SPIN, SPIN, LOW, SPIN, 1),
    (BOTH_SPIN, SPIN, LOW, SPIN, 1),
    (BOTH_STRAIGHT, SPIN, LOW, SPIN, 0),
    (BOTH_STRAIGHT, STRAIGHT, HIGH, STRAIGHT, 1),
    (BOTH_STRAIGHT, STRAIGHT, HIGH, STRAIGHT, 1),
    (BOTH_SPIN, SPIN, LOW, SPIN, 1),
]


def is_a_best_choice(learner: TableLearner, row: int, choice: int) -> bool:
    bounds = learner.rule.scores(learner.successes[row], learner.tries[row], np.zeros(1))
    return bool(bounds[choice] >= bounds.max() - TIE_TOLERANCE)


def test_table_1_reinforcements_follow_from_its_cues_and_actions():
    for cue, leader, _, follower, reinforcement in TABLE_1:
        assert task_reinforcement(PAPER_TASK, cue, (leader, follower)) == reinforcement


def test_table_1_converges_at_thirteen():
    assert (
        convergence_iteration([row[4] for row in TABLE_1], [row[0] for row in TABLE_1], n_cues=2)
        == 13
    )


def test_every_choice_in_table_1_is_one_interval_estimation_could_make_in_bound_mode():
    # Bound mode: the leader learns cue -> action; spin always says low, straight high.
    leader = TableLearner(IntervalEstimation(), rows=2, choices=2)
    follower = TableLearner(IntervalEstimation(), rows=2, choices=2)
    for number, (cue, action, signal, follower_action, reinforcement) in enumerate(TABLE_1, 1):
        assert signal == action, f"row {number}: the word is tied to the action"
        assert is_a_best_choice(leader, cue, action), f"row {number}: leader"
        assert is_a_best_choice(follower, signal, follower_action), f"row {number}: follower"
        leader.update(cue, action, reinforcement)
        follower.update(signal, follower_action, reinforcement)


def test_table_1_is_not_a_pair_mode_run():
    # In pair mode row 5 repeats the failed (spin, low) while two pairs are still untried.
    leader = TableLearner(IntervalEstimation(), rows=2, choices=4)
    for number, (cue, action, signal, _, reinforcement) in enumerate(TABLE_1, 1):
        pair = action + 2 * signal
        if not is_a_best_choice(leader, cue, pair):
            assert number == 5
            return
        leader.update(cue, pair, reinforcement)
    pytest.fail("every row was a best pair-mode choice")
