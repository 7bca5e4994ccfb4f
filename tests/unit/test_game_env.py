"""The signalling game under PettingZoo's own API and seed tests."""

import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from world.engines.game_env import env, parallel_env


def test_parallel_api():
    parallel_api_test(parallel_env(robots=3, words=2, iterations=50), num_cycles=200)


def test_aec_api():
    api_test(env(robots=3, words=2, iterations=50), num_cycles=200)


def test_seeds_make_the_same_games():
    parallel_seed_test(lambda: parallel_env(robots=2, words=3, iterations=40), num_cycles=100)
    seed_test(lambda: env(robots=2, words=3, iterations=40), num_cycles=100)


def test_reward_is_task_based_and_comes_after_the_followers_act():
    game = parallel_env(robots=2, words=2, iterations=5)
    observations, _ = game.reset(seed=7)
    cue = observations["leader"]
    _, rewards, *_ = game.step({"leader": cue + 2 * 0, "f1": 0})  # say word 0, do action cue
    assert rewards == {"leader": 0.0, "f1": 0.0}
    _, rewards, *_ = game.step({"leader": 0, "f1": cue})
    assert rewards == {"leader": 1.0, "f1": 1.0}


def test_a_reset_without_a_seed_plays_the_seed_the_game_was_made_with():
    def cues(game, **reset):
        observations, _ = game.reset(**reset)
        seen = [int(observations["leader"])]
        for _ in range(10):
            game.step({"leader": 0, "f1": 0})
            observations, *_ = game.step({"leader": 0, "f1": 0})
            seen.append(int(observations["leader"]))
        return seen

    made_with_5 = parallel_env(robots=2, words=8, iterations=50, seed=5)
    assert cues(made_with_5) == cues(parallel_env(robots=2, words=8, iterations=50), seed=5)
    assert cues(made_with_5) != cues(parallel_env(robots=2, words=8, iterations=50), seed=0)
