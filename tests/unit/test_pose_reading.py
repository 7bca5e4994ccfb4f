"""The arena reads every pose in one C call where `make` built it (world/steering.c), and
rounds them there for the log and the dashboards: the numbers must be Python's to the bit, the
rounding `round(value, POSE_DECIMALS)`'s, ties and signed zeros included, or a log written by
a world with the library would differ from one written without it."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import world.steering
from world.physics import Arena, pose_of
from world.poses import POSE_DECIMALS, Pose, PoseTable

native = world.steering.native_steps
SCALE = float(10**POSE_DECIMALS)


def same_float(a: float, b: float) -> bool:
    return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (
        math.isnan(a) and math.isnan(b)
    )


@pytest.mark.timeout(60)
@settings(max_examples=3000, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.integers(0, 22))
def test_c_rounds_any_number_as_python_rounds_it(value, decimals):
    assert native is not None
    assert same_float(native.round_decimals(value, decimals), round(value, decimals)), value


@pytest.mark.timeout(60)
@settings(max_examples=3000, deadline=None)
@given(st.integers(-(10**8), 10**8), st.integers(-4, 4))
def test_c_rounds_numbers_beside_a_half_as_python_rounds_them(whole, steps):
    # Where the product by the scale rounds onto a half, or just off it, or the value is
    # one or a few doubles from the decimal half way between two results.
    value = (whole + 0.5) / SCALE
    for _ in range(abs(steps)):
        value = math.nextafter(value, math.copysign(math.inf, steps))
    assert same_float(native.round_decimals(value, POSE_DECIMALS), round(value, POSE_DECIMALS)), (
        value
    )


@pytest.mark.timeout(60)
def test_c_rounds_exact_ties_to_even_as_python_does():
    # j / 32 for odd j is exactly half way at 4 decimals (1/32 = 0.03125): ties, to even.
    ties = np.arange(-200_001, 200_002, 2) / 32
    assert POSE_DECIMALS == 4
    assert round(1 / 32, 4) == 0.0312 and round(3 / 32, 4) == 0.0938
    for value in ties.tolist():
        assert same_float(
            native.round_decimals(value, POSE_DECIMALS), round(value, POSE_DECIMALS)
        ), value


@pytest.mark.timeout(60)
@pytest.mark.parametrize("robots", [1, 32])
def test_a_table_read_in_c_holds_the_getters_poses_and_their_rounding(robots, monkeypatch):
    ids = [f"r{i}" for i in range(robots)]
    arena = Arena(ids, seed=11)
    draws = np.random.default_rng(robots)
    for _ in range(5):
        arena.apply(dict(zip(ids, draws.integers(0, 6, robots).tolist(), strict=True)))
        table = arena.poses()
        expected = {r: pose_of(body) for r, body in arena.bodies.items()}
        assert dict(table) == expected
        assert table.rounded() == {r: pose.rounded() for r, pose in expected.items()}
        assert table.rounded_of(ids[-1]) == expected[ids[-1]].rounded()
        assert table.numbers_of(ids[::-1]) == tuple(
            v
            for r in ids[::-1]
            for v in (expected[r].x_m, expected[r].y_m, expected[r].heading_rad)
        )
        monkeypatch.setattr(world.steering, "native_steps", None)
        assert arena.poses() == table and arena.poses().rounded() == table.rounded()
        monkeypatch.undo()


@pytest.mark.timeout(60)
def test_the_table_follows_robots_that_come_and_go():
    arena = Arena(["a", "b"], seed=2)
    assert list(arena.poses()) == ["a", "b"]
    arena.add_robot("c", Pose(1.0, 1.0, 0.5))
    arena.remove_robot("a")
    table = arena.poses()
    assert list(table) == ["b", "c"] and table["c"] == Pose(1.0, 1.0, 0.5)
    assert PoseTable.of({}).rounded() == {}
