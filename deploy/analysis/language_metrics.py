"""Language metrics of the emergent-communication literature, over (meaning, message) pairs.

A meaning is a tuple of attribute values (one attribute for the paper's cues; verb and
modifier for compositional utterances); a message is a tuple of symbols. Definitions follow
EGG's `language_analysis`: topographic similarity (Brighton & Kirby 2006), positional and
bag-of-symbols disentanglement (Chaabouni et al. 2020), context independence (Bogin et al.
2018), message entropy and the mutual information between messages and meanings, in bits.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Hashable, Sequence

Meaning = tuple[Hashable, ...]
Message = tuple[Hashable, ...]


def entropy(values: Sequence[Hashable]) -> float:
    """Shannon entropy of the empirical distribution of values, in bits."""
    if not values:
        return 0.0
    total = len(values)
    return -sum(c / total * math.log2(c / total) for c in Counter(values).values())


def mutual_information(xs: Sequence[Hashable], ys: Sequence[Hashable]) -> float:
    return entropy(xs) + entropy(ys) - entropy(list(zip(xs, ys, strict=True)))


def message_entropy(messages: Sequence[Message]) -> float:
    return entropy(list(messages))


def meaning_message_information(meanings: Sequence[Meaning], messages: Sequence[Message]) -> float:
    return mutual_information(list(meanings), list(messages))


def _hamming(a: Sequence[Hashable], b: Sequence[Hashable]) -> int:
    return sum(x != y for x, y in itertools.zip_longest(a, b))


def topographic_similarity(meanings: Sequence[Meaning], messages: Sequence[Message]) -> float:
    """Spearman correlation of pairwise meaning distances against message distances (Hamming,
    both); 0 where either side does not vary."""
    from scipy.stats import spearmanr

    pairs = list(itertools.combinations(range(len(meanings)), 2))
    meaning_distances = [_hamming(meanings[i], meanings[j]) for i, j in pairs]
    message_distances = [_hamming(messages[i], messages[j]) for i, j in pairs]
    if len(set(meaning_distances)) < 2 or len(set(message_distances)) < 2:
        return 0.0
    correlation = float(spearmanr(meaning_distances, message_distances).statistic)
    return 0.0 if math.isnan(correlation) else correlation


def _disentanglement(variables: list[list[Hashable]], attributes: list[list[Hashable]]) -> float:
    """Mean over informative variables of (top MI - second MI) / H(variable)."""
    scores = []
    for variable in variables:
        information = sorted((mutual_information(variable, a) for a in attributes), reverse=True)
        spread = entropy(variable)
        if spread > 0 and information:
            second = information[1] if len(information) > 1 else 0.0
            scores.append((information[0] - second) / spread)
    return sum(scores) / len(scores) if scores else 0.0


def _attributes(meanings: Sequence[Meaning]) -> list[list[Hashable]]:
    return [[m[i] for m in meanings] for i in range(len(meanings[0]))] if meanings else []


def positional_disentanglement(meanings: Sequence[Meaning], messages: Sequence[Message]) -> float:
    width = max((len(m) for m in messages), default=0)
    positions = [[m[j] if j < len(m) else None for m in messages] for j in range(width)]
    return _disentanglement(positions, _attributes(meanings))


def bag_of_symbols_disentanglement(
    meanings: Sequence[Meaning], messages: Sequence[Message]
) -> float:
    vocabulary = sorted({s for m in messages for s in m}, key=repr)
    counts: list[list[Hashable]] = [[m.count(s) for m in messages] for s in vocabulary]
    return _disentanglement(counts, _attributes(meanings))


def context_independence(meanings: Sequence[Meaning], messages: Sequence[Message]) -> float:
    """Mean over concepts c of p(v_c | c) * p(c | v_c), v_c the symbol most predictive of c;
    a concept is one attribute's value, (attribute index, value)."""
    concept_symbol: Counter[tuple[Hashable, Hashable]] = Counter()
    concept_total: Counter[Hashable] = Counter()
    symbol_total: Counter[Hashable] = Counter()
    for meaning, message in zip(meanings, messages, strict=True):
        concepts = [(i, value) for i, value in enumerate(meaning)]
        for concept in concepts:
            concept_total[concept] += 1
            for sign in set(message):
                concept_symbol[(concept, sign)] += 1
        for sign in set(message):
            symbol_total[sign] += 1
    scores = []
    for wanted, total in concept_total.items():
        candidates = [
            (n / symbol_total[s], s) for (c, s), n in concept_symbol.items() if c == wanted
        ]
        if not candidates:
            scores.append(0.0)
            continue
        p_concept_given_symbol, symbol = max(candidates, key=lambda item: (item[0], repr(item[1])))
        scores.append(concept_symbol[(wanted, symbol)] / total * p_concept_given_symbol)
    return sum(scores) / len(scores) if scores else 0.0


def all_metrics(meanings: Sequence[Meaning], messages: Sequence[Message]) -> dict[str, float]:
    return {
        "topographic_similarity": topographic_similarity(meanings, messages),
        "positional_disentanglement": positional_disentanglement(meanings, messages),
        "bag_of_symbols_disentanglement": bag_of_symbols_disentanglement(meanings, messages),
        "context_independence": context_independence(meanings, messages),
        "message_entropy_bits": message_entropy(messages),
        "mutual_information_bits": meaning_message_information(meanings, messages),
    }
