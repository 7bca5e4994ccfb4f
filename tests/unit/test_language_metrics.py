"""The language metrics on hand-built languages: compositional, holistic, degenerate."""

import itertools
import random

import pytest

from deploy.analysis.language_metrics import (
    all_metrics,
    bag_of_symbols_disentanglement,
    context_independence,
    entropy,
    meaning_message_information,
    message_entropy,
    positional_disentanglement,
    topographic_similarity,
)

MEANINGS = list(itertools.product(range(4), range(4)))  # (verb, modifier)
COMPOSITIONAL = [(f"v{verb}", f"m{modifier}") for verb, modifier in MEANINGS]
_shuffled = list(COMPOSITIONAL)
random.Random(3).shuffle(_shuffled)
HOLISTIC = _shuffled  # every meaning its own message, with no structure
DEGENERATE = [("a", "a")] * len(MEANINGS)


def test_a_perfectly_compositional_language_scores_one_everywhere():
    assert topographic_similarity(MEANINGS, COMPOSITIONAL) == pytest.approx(1.0)
    assert positional_disentanglement(MEANINGS, COMPOSITIONAL) == pytest.approx(1.0)
    assert bag_of_symbols_disentanglement(MEANINGS, COMPOSITIONAL) == pytest.approx(1.0)
    assert context_independence(MEANINGS, COMPOSITIONAL) == pytest.approx(1.0)


def test_a_holistic_language_is_as_informative_but_not_structured():
    compositional = all_metrics(MEANINGS, COMPOSITIONAL)
    holistic = all_metrics(MEANINGS, HOLISTIC)
    assert holistic["mutual_information_bits"] == pytest.approx(4.0)
    assert holistic["message_entropy_bits"] == pytest.approx(4.0)
    assert holistic["topographic_similarity"] < 0.5
    assert holistic["positional_disentanglement"] < compositional["positional_disentanglement"]
    assert holistic["context_independence"] < compositional["context_independence"]


def test_a_degenerate_language_carries_nothing():
    metrics = all_metrics(MEANINGS, DEGENERATE)
    assert metrics["message_entropy_bits"] == 0.0
    assert metrics["mutual_information_bits"] == 0.0
    assert metrics["topographic_similarity"] == 0.0
    assert metrics["positional_disentanglement"] == 0.0


def test_entropy_and_information_in_bits():
    assert entropy(["a", "b", "a", "b"]) == pytest.approx(1.0)
    assert message_entropy([("x",)] * 3) == 0.0
    assert meaning_message_information([(0,), (1,)], [("a",), ("b",)]) == pytest.approx(1.0)


def test_the_papers_two_word_lexicon_is_fully_informative():
    meanings = [(0,), (1,)] * 5
    messages = [("low",), ("high",)] * 5
    assert meaning_message_information(meanings, messages) == pytest.approx(1.0)
    assert context_independence(meanings, messages) == pytest.approx(1.0)
