"""The bench's replay of a population robot's callbacks, warm and cold."""

import pytest

from deploy.experiments.cold import callback_costs


@pytest.mark.timeout(60)
def test_the_replayed_robot_plays_every_game_the_recorded_one_played():
    # 8 robots in pair games: every robot plays every round.
    figures = callback_costs(rounds=20)
    assert figures["games"] == 20
    assert figures["messages"] > 20
    assert figures["warm_us_per_game"] > 0 and figures["cold_us_per_game"] > 0
