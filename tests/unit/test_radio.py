import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.radio import (
    DECODED_PACKETS_AT_MOST,
    MAX_WORDS,
    RadioLink,
    _heard_kept,
    decode_packets,
    decode_utterance,
    encode_utterance,
    encode_word,
    heard_of,
    packets_per_word,
)
from agents.randomness import DecisionSource
from schemas.radio import RadioFaults

VOCABULARIES = [2, 16, 17, 40, 120, 121, 300, 560, 4368, MAX_WORDS]


@pytest.mark.parametrize("words", VOCABULARIES)
def test_every_word_survives_a_clean_channel(words):
    sample = range(words) if words <= 600 else range(0, words, 97)
    for word in sample:
        packets = encode_word(word, words=words)
        assert len(packets) == packets_per_word(words) == len(set(packets))
        assert all(0 <= p < 16 for p in packets)
        assert decode_packets(packets, words=words) == (word, "heard")


@pytest.mark.parametrize(
    ("words", "packets"),
    [(2, 1), (16, 1), (17, 2), (40, 2), (120, 2), (121, 3), (300, 3), (560, 3), (561, 4)],
)
def test_packets_per_word(words, packets):
    assert packets_per_word(words) == packets


def test_more_words_than_the_framing_holds_are_refused():
    with pytest.raises(ValueError, match=r"1\.\.12870 words"):
        packets_per_word(MAX_WORDS + 1)


def test_framing_costs_four_bits_per_packet_against_the_information():
    # 300 words: 3 packets, 12 bits on air for log2(300) = 8.2 bits of information.
    assert 4 * packets_per_word(300) == 12
    assert math.ceil(math.log2(300)) == 9


channel_ops = st.lists(
    st.one_of(
        st.tuples(st.just("drop"), st.integers(0, 20)),
        st.tuples(st.just("duplicate"), st.integers(0, 20)),
        st.tuples(st.just("swap"), st.integers(0, 20), st.integers(0, 20)),
    ),
    max_size=12,
)


@settings(max_examples=400, deadline=None)
@given(words=st.sampled_from([2, 16, 40, 300, 2000]), seed=st.integers(0, 10**6), ops=channel_ops)
def test_drops_duplicates_and_reorders_never_yield_a_wrong_word(words, seed, ops):
    word = seed % words
    packets = list(encode_word(word, words=words))
    for op in ops:
        if not packets:
            break
        if op[0] == "drop":
            packets.pop(op[1] % len(packets))
        elif op[0] == "duplicate":
            packets.insert(op[1] % (len(packets) + 1), packets[op[1] % len(packets)])
        else:
            i, j = op[1] % len(packets), op[2] % len(packets)
            packets[i], packets[j] = packets[j], packets[i]
    decoded, outcome = decode_packets(tuple(packets), words=words)
    assert decoded in (word, None)
    assert (decoded is None) == (outcome != "heard")


def test_a_corrupted_bit_can_yield_a_wrong_word():
    # Measured, not prevented: flipping one bit of a 1-packet word is another word.
    assert decode_packets((encode_word(3, words=16)[0] ^ 1,), words=16) == (2, "heard")


def link(faults: RadioFaults, seed: int = 1) -> RadioLink:
    return RadioLink(faults, DecisionSource(seed), 0, 1)


def test_accounting_balances_under_every_fault():
    faults = RadioFaults(
        drop=0.1,
        burst_enter=0.05,
        burst_leave=0.3,
        late=0.05,
        corrupt=0.05,
        duplicate=0.1,
        reorder=0.2,
    )
    radio = link(faults)
    for iteration in range(1, 2001):
        radio.receive(encode_word(iteration % 300, words=300), iteration=iteration, words=300)
    stats = radio.stats
    assert stats.packets_sent == 3 * 2000
    assert stats.packets_sent == stats.packets_delivered + stats.packets_dropped
    assert stats.words_sent == stats.words_heard + stats.words_lost + stats.words_garbled == 2000
    assert stats.packets_duplicated > 0 and stats.packets_late > 0 and stats.packets_corrupted > 0


def test_independent_drop_rate_is_what_was_asked():
    radio = link(RadioFaults(drop=0.2))
    for iteration in range(1, 5001):
        radio.receive((5,), iteration=iteration, words=16)
    assert radio.stats.packets_dropped / radio.stats.packets_sent == pytest.approx(0.2, abs=0.02)


def loss_runs(faults: RadioFaults) -> list[int]:
    radio, runs, run = link(faults), [], 0
    for iteration in range(1, 20001):
        delivery = radio.transmit((5,), iteration=iteration)
        if delivery.dropped:
            run += 1
        elif run:
            runs.append(run)
            run = 0
    return runs


def test_bursts_lose_packets_in_runs():
    bursty = loss_runs(RadioFaults(burst_enter=0.05, burst_leave=0.2))
    independent = loss_runs(RadioFaults(drop=0.2))
    assert np.mean(bursty) > 3 * np.mean(independent)


def test_the_air_is_a_pure_function_of_seed_link_and_iteration():
    faults = RadioFaults(drop=0.3, reorder=0.5, duplicate=0.3)
    first = [link(faults, 4).transmit((1, 2, 3), iteration=i) for i in range(1, 200)]
    again = [link(faults, 4).transmit((1, 2, 3), iteration=i) for i in range(1, 200)]
    other = [link(faults, 5).transmit((1, 2, 3), iteration=i) for i in range(1, 200)]
    assert first == again != other


def test_reordering_shuffles_but_keeps_the_word():
    radio = link(RadioFaults(reorder=1.0))
    orders = {radio.transmit((1, 2, 3), iteration=i).packets for i in range(1, 50)}
    assert len(orders) > 1
    assert all(sorted(order) == [1, 2, 3] for order in orders)


def test_a_transmission_too_long_to_be_sent_is_heard_but_not_kept():
    whole = encode_utterance((3,), (5,))
    flood = whole * (DECODED_PACKETS_AT_MOST // len(whole) + 1)
    assert heard_of(whole, (5,)).words == (3,)
    asked = _heard_kept.cache_info()
    assert heard_of(flood, (5,)).words == (3,)
    assert heard_of(flood, (5,)).words == (3,)
    after = _heard_kept.cache_info()
    assert (after.hits, after.misses, after.currsize) == (asked.hits, asked.misses, asked.currsize)
    heard_of(whole, (5,))
    assert _heard_kept.cache_info().hits == asked.hits + 1


@given(
    st.lists(st.integers(0, 15), max_size=40).map(tuple),
    st.sampled_from([(2,), (16,), (120,), (4, 4), (8, 3)]),
)
def test_what_a_receiver_hears_is_what_the_packets_decode_to(packets, vocabularies):
    decoded = decode_utterance(packets, vocabularies)
    heard = heard_of(packets, vocabularies)
    outcomes = [outcome for _, outcome in decoded]
    assert heard.words == tuple(word for word, _ in decoded)
    assert (heard.heard, heard.lost, heard.garbled) == tuple(
        outcomes.count(o) for o in ("heard", "lost", "garbled")
    )
