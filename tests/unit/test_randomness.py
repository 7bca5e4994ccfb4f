import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from agents.randomness import BatchedDecisionSource, DecisionSource, Purpose, RobotDraws, uniform


def test_scalar_and_batched_uniforms_are_bit_identical():
    seeds = np.array([0, 1, 7, 2**62 + 5])
    batched = BatchedDecisionSource(seeds).uniforms(3, 11, Purpose.CHOICE, 4)
    for row, seed in enumerate(seeds):
        assert (
            batched[row].tolist()
            == DecisionSource(int(seed)).uniforms(3, 11, Purpose.CHOICE, 4).tolist()
        )


def test_each_coordinate_changes_the_draw():
    base = uniform(1, 2, 3, Purpose.CHOICE, 0)
    others = {
        uniform(2, 2, 3, Purpose.CHOICE, 0),
        uniform(1, 3, 3, Purpose.CHOICE, 0),
        uniform(1, 2, 4, Purpose.CHOICE, 0),
        uniform(1, 2, 3, Purpose.CUE, 0),
        uniform(1, 2, 3, Purpose.CHOICE, 1),
    }
    assert base not in others and len(others) == 5


def test_uniforms_look_uniform():
    draws = BatchedDecisionSource(np.arange(20_000)).uniform(0, 1, Purpose.CUE)
    assert draws.min() >= 0.0 and draws.max() < 1.0
    histogram, _ = np.histogram(draws, bins=10, range=(0, 1))
    assert np.all(np.abs(histogram - 2000) < 200)


def test_draws_for_many_robots_are_the_scalar_draws():
    seed, robots = 2**40 + 3, [0, 5, 0x100000, 0x100000 + 63]
    draws = RobotDraws(seed, robots)
    for iteration in (1, 2, 977):
        keys = draws.round_keys(iteration)
        for purpose, slot in ((Purpose.PAIRING, 0), (Purpose.MIGRATION, 0), (Purpose.MIGRATION, 1)):
            scalar = [DecisionSource(seed).uniform(r, iteration, purpose, slot) for r in robots]
            assert draws.uniforms(keys, purpose, slot).tolist() == scalar


@given(
    seed=st.integers(0, 2**63 - 1),
    robot=st.integers(0, 0x20000),
    iteration=st.integers(0, 2**40),
    purpose=st.sampled_from(list(Purpose)),
    count=st.integers(0, 6),
)
def test_a_robots_list_of_uniforms_is_its_uniforms_one_by_one(
    seed, robot, iteration, purpose, count
):
    source = DecisionSource(seed)
    expected = [uniform(seed, robot, iteration, purpose, slot) for slot in range(count)]
    assert source.uniform_list(robot, iteration, purpose, count) == expected
    assert source.uniform_list(robot, iteration, purpose, count) == expected  # asked again
