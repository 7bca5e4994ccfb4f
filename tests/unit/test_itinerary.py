"""What every arena follows alike: the population's places and games, round by round, as the
in-process engine draws them."""

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.randomness import DecisionSource
from world.itinerary import Itinerary
from world.population import first_arenas, games_of_round, moves_after_round


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**63 - 1),
    robots=st.integers(2, 40),
    arenas=st.integers(1, 5),
    game_size=st.integers(2, 3),
    migration=st.sampled_from([0.0, 0.05, 0.3, 1.0]),
)
def test_the_itinerary_draws_the_games_and_moves_of_the_in_process_engine(
    seed, robots, arenas, game_size, migration
):
    decisions = DecisionSource(seed)
    itinerary = Itinerary(seed, robots, arenas, game_size, migration)
    arena_of = first_arenas(robots, arenas)
    last_game = [0] * robots
    for round_ in range(1, 150):  # past a block of draws
        held = [[r for r, here in enumerate(arena_of) if here == a] for a in range(arenas)]
        games = [games_of_round(decisions, round_, held[a], game_size) for a in range(arenas)]
        assert itinerary.round == round_
        assert itinerary.games() == games
        assert [itinerary.members(a) for a in range(arenas)] == held
        assert itinerary.last_game == last_game
        for game in (game for of_arena in games for game in of_arena):
            for robot in game:
                last_game[robot] = round_
        moves = moves_after_round(decisions, round_, arena_of, arenas, migration)
        assert itinerary.advance() == moves
        for robot, _, to in moves:
            arena_of[robot] = to
