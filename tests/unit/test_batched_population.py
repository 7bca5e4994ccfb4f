"""The batched population engine makes the in-process engine's choices, seed by seed."""

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import settings as examples
from hypothesis import strategies as st

from agents.brains import learned_choice
from agents.learners import TableState
from deploy.experiments.population_sweep import convergence_rounds
from schemas.population import PopulationSettings
from tests.helpers import invoke
from world.engines.batched_population import learned_choices, play_population_batched
from world.engines.population import play_population
from world.population import convergence_round

SEEDS = np.arange(3, 8)


def per_robot(settings, record):
    """An in-process round as the batched engine records it: per robot, the action it took,
    the word it said and its reinforcement (-1: sat out, did not speak)."""
    took, said, reinforced = (np.full(settings.robots, -1) for _ in range(3))
    for game in record.games:
        took[game.speaker], said[game.speaker] = game.action, game.word
        reinforced[game.speaker] = game.reinforcement
        for hearer, action in zip(game.hearers, game.hearer_actions, strict=True):
            took[hearer], reinforced[hearer] = action, game.reinforcement
    return took, said, reinforced


@pytest.mark.parametrize(
    "flags",
    [
        {"robots": 8, "rounds": 60},
        {"robots": 9, "arenas": 3, "migration": 0.2, "rounds": 60},
        {"robots": 10, "arenas": 2, "game_size": 3, "migration": 0.1, "rounds": 50, "words": 3},
        {
            "robots": 7,
            "arenas": 2,
            "migration": 0.3,
            "rounds": 50,
            "cues": 4,
            "words": 4,
            "learner": {"name": "ie-stay"},
        },
        {"robots": 6, "rounds": 50, "learner": {"name": "odometer"}},
        {"robots": 6, "rounds": 40, "learner": {"name": "thompson"}},
    ],
)
def test_batched_population_equals_the_in_process_one_seed_by_seed(flags):
    settings = PopulationSettings(**flags)
    batched = play_population_batched(settings, SEEDS, record=True)
    for i, seed in enumerate(SEEDS):
        played = play_population(settings.model_copy(update={"seed": int(seed)}))
        for record, arrays in zip(played.records, batched.recorded, strict=True):
            took, said, reinforced = per_robot(settings, record)
            assert took.tolist() == arrays.action[i].tolist()
            assert said.tolist() == arrays.word[i].tolist()
            assert reinforced.tolist() == arrays.reinforcement[i].tolist()
            assert record.success == pytest.approx(arrays.success[i], abs=1e-12)
            assert record.success_by_arena == pytest.approx(tuple(arrays.success_by_arena[i]))
        summary = played.summary()
        assert summary.dialects == batched.dialects[i]
        success = batched.success[:, i]
        expected = summary.convergence_round
        assert convergence_rounds(success[:, None])[0] == (-1 if expected is None else expected)
        assert convergence_round(success.tolist()) == expected


def test_the_population_sweep_prints_convergence_and_dialects(tmp_path):
    path = tmp_path / "sweep.json"
    result = invoke(
        "sweep", "--population", "8", "--seeds", "20", "--iterations", "100", "--json", str(path)
    )
    assert result.exit_code == 0, result.output
    assert "population of 8 in 1 arenas" in result.output
    document = json.loads(path.read_text())
    assert len(document["per_seed"]) == 20
    assert document["convergence"]["seeds"] == 20
    assert sum(document["dialects"].values()) == 20


def test_population_flags_of_the_sweep_need_a_population():
    result = invoke("sweep", "--arenas", "2", "--seeds", "2")
    assert result.exit_code == 2
    assert "go with --population" in result.output


def test_the_fitted_exponent_finds_a_power_law_and_brackets_it():
    from deploy.experiments.report.population import fitted_exponent

    generator = np.random.default_rng(1)
    by_size = {
        n: np.round(3 * n**1.5 * generator.uniform(0.8, 1.25, size=200)).astype(np.int64)
        for n in (4, 8, 16, 32, 64)
    }
    by_size[64][:5] = -1  # seeds that never converged are left out
    slope, low, high = fitted_exponent(by_size, resamples=200)
    assert low <= slope <= high
    assert abs(slope - 1.5) < 0.05 and high - low < 0.1
    assert fitted_exponent({4: np.array([-1, -1]), 8: np.array([10])}) is None


def test_mutually_intelligible_robots_form_one_language_whatever_their_synonyms():
    from world.engines.batched_population import _dialects, _languages

    appropriate = np.array([[0, 0], [1, 1]])
    # Robots 0 and 1 say different words for cue 0 but each understands both; robot 2 hears
    # word 0 wrongly: it understands neither, and nobody understands it.
    said_action = np.array([[[0, 1], [0, 1], [0, 1]]])
    said_word = np.array([[[0, 1], [2, 1], [0, 1]]])
    does = np.array([[[0, 1, 0], [0, 1, 0], [1, 1, 1]]])
    assert _languages(appropriate, said_action, said_word, does).tolist() == [2]
    assert _dialects(said_word)[0].tolist() == [2]


@examples(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=1, max_size=6))
def test_a_row_learned_one_at_a_time_is_the_batched_engines_learned_choice(cells):
    """Counts of successes and tries (small integers, so that rates tie exactly): the choice of
    one row, worked out on plain floats, is the batched engine's, ties and all."""
    counts = [(min(pair), max(pair)) for pair in cells]
    state = TableState.zeros(rows=1, choices=len(counts))
    state.successes[0] = [s for s, _ in counts]
    state.tries[0] = [t for _, t in counts]
    one = learned_choice(state.successes[0], state.tries[0])
    assert (-1 if one is None else one) == int(learned_choices(state)[0])
