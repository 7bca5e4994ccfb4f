"""The bare population's pairing: what the bench's floor plays must be a population's games."""

from hypothesis import given
from hypothesis import strategies as st

from bus.bare_population import members, pairs


@given(robots=st.integers(2, 64), arenas=st.integers(1, 8), round_=st.integers(0, 10_000))
def test_every_round_pairs_each_robot_of_an_arena_once(robots, arenas, round_):
    for arena in range(arenas):
        held = members(arena, robots=robots, arenas=arenas)
        games = pairs(held, round_)
        played = [robot for game in games for robot in game]
        assert len(played) == len(set(played)) == len(held) - len(held) % 2
        assert set(played) <= set(held)


def test_partners_change_from_round_to_round():
    held = members(0, robots=32, arenas=4)
    partners = {frozenset(game) for round_ in range(8) for game in pairs(held, round_)}
    assert len(partners) > 2 * len(held)
