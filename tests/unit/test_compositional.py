"""The compositional scenario: utterances on the radio, the two learners, memory, held-out
combinations, and the batched engine against the scalar one."""

import itertools

import numpy as np
import pytest
from pydantic import ValidationError

from agents.brains import table_memory
from agents.radio import (
    RadioLink,
    decode_utterance,
    encode_utterance,
    encode_word,
)
from agents.randomness import DecisionSource
from deploy.experiments.sweep import sweep
from schemas.learner_settings import LearnerSettings
from schemas.names import robot_ids
from schemas.radio import RadioFaults
from schemas.settings import GameSettings
from world.engines.batched_compositional import play_compositional_batched
from world.engines.scalar import Troupe, lexicon, play
from world.model import WorldModel

pytestmark = pytest.mark.timeout(120)


def game(learner: str = "compositional", **fields: object) -> GameSettings:
    return GameSettings.model_validate(
        {"scenario": "compositional", "learner": LearnerSettings(name=learner), **fields},
        strict=False,
    )


def test_the_scenario_sets_cues_words_and_actions_to_verbs_times_modifiers():
    settings = game(verbs=4, modifiers=3)
    assert (settings.n_cues, settings.n_words, settings.n_actions) == (12, 12, 12)
    assert settings.radio_vocabularies == (4, 3)
    assert settings.utterance_words(7) == (2, 1)
    assert settings.utterance((2, 1)) == 7
    assert settings.utterance((2, None)) is None
    assert settings.action_label(7) == "turn-left quickly"
    assert settings.first_task.appropriate[7] == (7, 7)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"scenario": "paper", "verbs": 3}, "belong to --scenario compositional"),
        ({"scenario": "paper", "learner": {"name": "compositional"}}, "needs --scenario"),
        ({"scenario": "compositional", "cues": 5}, "verbs x modifiers"),
        ({"scenario": "compositional", "verbs": 2, "held_out": 3}, "at most one combination"),
        ({"scenario": "compositional", "verbs": 7}, "less than or equal to 6"),
    ],
)
def test_bad_compositional_settings_are_refused_naming_the_problem(fields, message):
    with pytest.raises(ValidationError, match=message):
        GameSettings.model_validate(fields, strict=False)


def test_held_out_combinations_leave_every_verb_and_every_modifier_cued():
    settings = game(verbs=4, modifiers=3, held_out=4)
    training = [settings.utterance_words(c) for c in settings.training_cues]
    assert len(settings.held_out_cues) == 4
    assert {v for v, _ in training} == set(range(4))
    assert {m for _, m in training} == set(range(3))


def test_an_utterance_is_each_word_framed_in_its_own_half_of_the_packet_values():
    for verb, modifier in itertools.product(range(6), range(6)):
        packets = encode_utterance((verb, modifier), (6, 6))
        # Up to 8 words a position, a word is one packet.
        assert len(packets) == 2 and packets[0] < 8 <= packets[1]
        assert decode_utterance(packets[::-1], (6, 6)) == ((verb, "heard"), (modifier, "heard"))
        # Losing the verb's packets loses the verb only.
        assert decode_utterance(packets[1:], (6, 6)) == ((None, "lost"), (modifier, "heard"))
    assert encode_utterance((9,), (16,)) == encode_word(9, words=16)
    assert len(encode_utterance((40, 60), (70, 70))) == 8


def test_no_pattern_of_drops_and_duplicates_makes_another_utterance():
    heard = set()
    for verb, modifier in itertools.product(range(3), range(2)):
        packets = encode_utterance((verb, modifier), (3, 2))
        for mask in itertools.product((0, 1, 2), repeat=len(packets)):
            arrived = tuple(p for p, times in zip(packets, mask, strict=True) for _ in range(times))
            for word, _ in zip(decode_utterance(arrived, (3, 2)), (verb, modifier), strict=True):
                heard.add(word[0] in (None, verb, modifier))
    assert heard == {True}


def test_a_lossy_link_counts_every_word_of_an_utterance():
    link = RadioLink(RadioFaults(drop=0.3), DecisionSource(5), 0, 1)
    for iteration in range(1, 201):
        link.receive_utterance(
            encode_utterance((iteration % 3, iteration % 2), (3, 2)),
            iteration=iteration,
            vocabularies=(3, 2),
        )
    stats = link.stats
    assert stats.words_sent == 400
    assert stats.words_heard + stats.words_lost + stats.words_garbled == 400
    assert stats.packets_sent == stats.packets_delivered + stats.packets_dropped == 400


@pytest.mark.parametrize("leader", ["pair", "bound"])
def test_memory_in_the_sweep_json_is_what_the_brains_hold(leader):
    for learner in ("holistic", "compositional"):
        settings = game(learner, verbs=3, modifiers=3, leader=leader, robots=3)
        troupe = Troupe.build(settings)
        cells = settings.table_cells_by_robot()
        brains = [troupe.leader, *troupe.followers]
        for robot_id, brain in zip(robot_ids(3), brains, strict=True):
            assert table_memory(brain)["table_cells"] == cells[robot_id]
        document = sweep(settings.model_copy(update={"iterations": 5}), 2).as_json()
        assert document["memory"]["f2"] == table_memory(troupe.followers[1])
    holistic = game("holistic", verbs=3, modifiers=3, leader=leader).table_cells()
    compositional = game("compositional", verbs=3, modifiers=3, leader=leader).table_cells()
    assert compositional < holistic


def test_the_compositional_learner_understands_combinations_it_never_heard():
    settings = game(verbs=3, modifiers=2, held_out=2, leader="bound", iterations=600, seed=4)
    result = play(settings)
    held = set(settings.held_out_cues)
    assert not any(r.cue in held for r in result.records)
    assert result.convergence_iteration is not None
    learned = lexicon(result.troupe)
    assert learned["held_out_success"] == 1.0
    spoken = {row["cue"]: row for row in learned["leader"]}
    for cue in held:
        word = spoken[cue]["word"]
        understood = {row["word"]: row["action"] for row in learned["followers"]["f1"]}
        assert understood[word] == settings.action_label(cue) == spoken[cue]["action"]


def test_the_holistic_learner_knows_nothing_of_combinations_it_never_heard():
    settings = game("holistic", verbs=3, modifiers=2, held_out=2, leader="bound", iterations=600)
    learned = lexicon(play(settings.model_copy(update={"seed": 4})).troupe)
    assert learned["held_out_success"] == 0.0
    spoken = {row["cue"]: row for row in learned["leader"]}
    assert all(spoken[cue]["action"] is None for cue in settings.held_out_cues)


@pytest.mark.parametrize("learner", ["holistic", "compositional"])
@pytest.mark.parametrize("leader", ["pair", "bound"])
def test_the_batched_engine_plays_each_seed_as_the_scalar_engine(learner, leader):
    settings = game(learner, leader=leader, robots=3, held_out=1, iterations=300)
    batched = play_compositional_batched(settings, np.arange(6))
    assert batched.generalisation is not None
    for seed in range(6):
        scalar = play(settings.model_copy(update={"seed": seed}))
        expected = scalar.convergence_iteration
        assert batched.convergence[seed] == (-1 if expected is None else expected)
        assert batched.generalisation[seed] == lexicon(scalar.troupe)["held_out_success"]


def test_a_manner_is_the_speed_the_world_moves_a_robot_at():
    settings = game(verbs=2, modifiers=2)
    straight_slowly, straight_quickly = 2, 3
    travelled = {}
    for action in (straight_slowly, straight_quickly):
        world = WorldModel(settings, robot_ids(2), physics=True)
        world.begin(1)
        start = world.pose("leader")
        world.conclude(1, 0, {"leader": action, "f1": None})
        end = world.pose("leader")
        assert start is not None and end is not None
        travelled[action] = float(np.hypot(end.x_m - start.x_m, end.y_m - start.y_m))
    # Half and one and a half times the usual 0.15 m/s, for the one-second interval.
    assert travelled[straight_slowly] == pytest.approx(0.5 * 0.15, rel=0.1)
    assert travelled[straight_quickly] / travelled[straight_slowly] == pytest.approx(3, rel=0.01)
