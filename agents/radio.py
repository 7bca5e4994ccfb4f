"""The radio: words as 4-bit packets over a simulated air with seeded faults.

Framing. A word is sent as k distinct 4-bit values (a k-subset of 0..15, ranked by the
combinatorial number system), k the smallest with C(16, k) >= V: 1 packet up to 16 words, 2 up
to 120, 3 up to 560, ..., 8 up to 12,870. The receiver decodes the *set* of values it got: with
exactly k distinct values it is a word, with fewer it heard nothing whole. Because no word's set
contains another's, no pattern of drops, duplicates and reordering can yield a wrong word, only
a missing one; a corrupted bit can (its rate is measured). Cost: 4k bits per word against
ceil(log2 V) bits of information.

Utterances. A sequence of n words (the compositional scenario's verb, then modifier) splits the 16
values into n equal alphabets, one per position: the verb's packets are values 0..7, the
modifier's 8..15, each word framed as above within its alphabet. So a receiver tells which word
it heard by the values alone, whatever the air drops or reorders, and hears each word or not.

The air. The sender's transmission reaches each receiver's radio module whole over the bus;
there the receiver's link applies the faults packet by packet, each fault a pure function of
(seed, link, iteration, packet), so the in-process engines simulate exactly the same air.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, lru_cache
from math import comb

from agents.randomness import DecisionSource, Purpose
from schemas.radio import RadioFaults
from schemas.settings import GameSettings

PACKET_BITS = 4
PACKET_VALUES = 1 << PACKET_BITS
MAX_WORDS = comb(PACKET_VALUES, PACKET_VALUES // 2)
#: Uniforms drawn per packet: burst transition, burst loss, drop, late, corrupt, which bit,
#: duplicate; and one per transmission for the reorder decision and one per packet for its key.
DRAWS_PER_PACKET = 8
LINK_ROBOT_BASE = 0x10000


@cache
def packets_per_word(words: int, alphabet: int = PACKET_VALUES) -> int:
    """k: the fewest distinct values of the alphabet whose k-subsets number at least `words`."""
    most = comb(alphabet, alphabet // 2)
    if not 1 <= words <= most:
        raise ValueError(f"a radio vocabulary holds 1..{most} words, not {words}")
    return next(k for k in range(1, alphabet + 1) if comb(alphabet, k) >= words)


def encode_word(word: int, *, words: int, alphabet: int = PACKET_VALUES) -> tuple[int, ...]:
    """The word's k packet values, ascending."""
    if not 0 <= word < words:
        raise ValueError(f"word {word} is not in the vocabulary 0..{words - 1}")
    k = packets_per_word(words, alphabet)
    values, rank = [], word
    for position in range(k, 0, -1):
        value = position - 1
        while comb(value + 1, position) <= rank:
            value += 1
        values.append(value)
        rank -= comb(value, position)
    return tuple(sorted(values))


def decode_packets(
    packets: tuple[int, ...], *, words: int, alphabet: int = PACKET_VALUES
) -> tuple[int | None, str]:
    """(word, outcome): outcome is "heard", "lost" (too few distinct values) or "garbled"."""
    k = packets_per_word(words, alphabet)
    distinct = sorted(set(packets))
    if len(distinct) < k:
        return None, "lost"
    if len(distinct) > k:
        return None, "garbled"
    word = sum(comb(value, position) for position, value in enumerate(distinct, start=1))
    return (word, "heard") if word < words else (None, "garbled")


def encode_utterance(words: tuple[int, ...], vocabularies: tuple[int, ...]) -> tuple[int, ...]:
    """An utterance's packets: each word framed in its position's alphabet, in order."""
    if len(words) != len(vocabularies):
        raise ValueError(f"an utterance of {len(vocabularies)} words, not {len(words)}")
    alphabet = PACKET_VALUES // len(vocabularies)
    packets: list[int] = []
    for position, (word, vocabulary) in enumerate(zip(words, vocabularies, strict=True)):
        framed = encode_word(word, words=vocabulary, alphabet=alphabet)
        packets.extend(position * alphabet + value for value in framed)
    return tuple(packets)


def decode_utterance(
    packets: tuple[int, ...], vocabularies: tuple[int, ...]
) -> tuple[tuple[int | None, str], ...]:
    """Per position, (word, outcome) as decode_packets says."""
    alphabet = PACKET_VALUES // len(vocabularies)
    decoded = []
    for position, vocabulary in enumerate(vocabularies):
        low = position * alphabet
        mine = tuple(p - low for p in packets if low <= p < low + alphabet)
        decoded.append(decode_packets(mine, words=vocabulary, alphabet=alphabet))
    return tuple(decoded)


@dataclass(frozen=True)
class Heard:
    """What a receiver makes of the packets that reached it: each word of the utterance (None:
    not heard whole), and how many of them were heard, lost and garbled."""

    words: tuple[int | None, ...]
    heard: int
    lost: int
    garbled: int

    @classmethod
    def of(cls, decoded: tuple[tuple[int | None, str], ...]) -> Heard:
        outcomes = [outcome for _, outcome in decoded]
        return cls(
            tuple(word for word, _ in decoded),
            outcomes.count("heard"),
            outcomes.count("lost"),
            outcomes.count("garbled"),
        )


#: Distinct transmissions a receiver keeps what it heard of: a run's air delivers a few
#: patterns per word (whole, each loss, each duplicate), and decoding one anew was a tenth
#: of a follower's own work an iteration.
DECODED_PATTERNS = 4096
#: The longest transmission whose hearing is kept: any word sent, every packet duplicated.
#: A longer one (a broken or hostile sender) is decoded afresh, so the kept ones stay small.
DECODED_PACKETS_AT_MOST = 2 * PACKET_VALUES


def heard_of(packets: tuple[int, ...], vocabularies: tuple[int, ...]) -> Heard:
    if len(packets) <= DECODED_PACKETS_AT_MOST:
        return _heard_kept(packets, vocabularies)
    return _heard(packets, vocabularies)


def _heard(packets: tuple[int, ...], vocabularies: tuple[int, ...]) -> Heard:
    return Heard.of(decode_utterance(packets, vocabularies))


_heard_kept = lru_cache(maxsize=DECODED_PATTERNS)(_heard)


def utterance_packets(vocabularies: tuple[int, ...]) -> int:
    alphabet = PACKET_VALUES // len(vocabularies)
    return sum(packets_per_word(v, alphabet) for v in vocabularies)


def link_robot(sender_index: int, receiver_index: int) -> int:
    """The robot coordinate of a link's random draws."""
    return LINK_ROBOT_BASE + sender_index * 1024 + receiver_index


@dataclass(frozen=True)
class Delivery:
    packets: tuple[int, ...]
    dropped: int = 0
    late: int = 0
    duplicated: int = 0
    corrupted: int = 0


#: A delivery that lost, duplicated and corrupted nothing (its packets are the sender's).
WHOLE = Delivery(())


@dataclass
class LinkStats:
    packets_sent: int = 0
    packets_delivered: int = 0
    packets_dropped: int = 0
    packets_duplicated: int = 0
    packets_corrupted: int = 0
    packets_late: int = 0
    words_sent: int = 0
    words_heard: int = 0
    words_garbled: int = 0
    words_lost: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(vars(self))


@dataclass
class RadioLink:
    """The air between one sender and one receiver: its faults, burst state and counters."""

    faults: RadioFaults
    decisions: DecisionSource
    sender_index: int
    receiver_index: int
    in_burst: bool = False
    stats: LinkStats = field(default_factory=LinkStats)

    def __post_init__(self) -> None:
        # Asked at every transmission; comparing the faults with none builds a model each time.
        self._faultless = self.faults.faultless

    def transmit(self, packets: tuple[int, ...], *, iteration: int) -> Delivery:
        faults = self.faults
        if self._faultless:
            return Delivery(packets)
        robot = link_robot(self.sender_index, self.receiver_index)

        def draw(slot: int) -> float:
            return self.decisions.uniform(robot, iteration, Purpose.RADIO, slot)

        arrived: list[int] = []
        dropped = late = duplicated = corrupted = 0
        for position, value in enumerate(packets):
            base = position * DRAWS_PER_PACKET
            switch = faults.burst_leave if self.in_burst else faults.burst_enter
            if draw(base) < switch:
                self.in_burst = not self.in_burst
            if (self.in_burst and draw(base + 1) < faults.burst_drop) or draw(
                base + 2
            ) < faults.drop:
                dropped += 1
                continue
            if draw(base + 3) < faults.late:
                late += 1
                continue
            if draw(base + 4) < faults.corrupt:
                value ^= 1 << min(int(draw(base + 5) * PACKET_BITS), PACKET_BITS - 1)
                corrupted += 1
            arrived.append(value)
            if draw(base + 6) < faults.duplicate:
                arrived.append(value)
                duplicated += 1
        tail = len(packets) * DRAWS_PER_PACKET
        if len(arrived) > 1 and draw(tail) < faults.reorder:
            keys = [draw(tail + 1 + i) for i in range(len(arrived))]
            arrived = [v for _, v in sorted(zip(keys, arrived, strict=True))]
        return Delivery(tuple(arrived), dropped + late, late, duplicated, corrupted)

    def receive(self, packets: tuple[int, ...], *, iteration: int, words: int) -> int | None:
        """Pass a one-word transmission through the air, count it, and decode it."""
        return self.receive_utterance(packets, iteration=iteration, vocabularies=(words,))[0]

    def receive_utterance(
        self, packets: tuple[int, ...], *, iteration: int, vocabularies: tuple[int, ...]
    ) -> tuple[int | None, ...]:
        """The same for an utterance of several words: each word is heard or not. An empty
        transmission is one the bus never delivered: its packets count as sent and dropped."""
        if not packets:
            sent, lost = utterance_packets(vocabularies), len(vocabularies)
            self._count(sent, Delivery((), dropped=sent), Heard((None,) * lost, 0, lost, 0))
            return (None,) * lost
        # A clean air (most links, every iteration) delivers the packets as they were sent.
        delivery = WHOLE if self._faultless else self.transmit(packets, iteration=iteration)
        heard = heard_of(packets if self._faultless else delivery.packets, vocabularies)
        self._count(len(packets), delivery, heard)
        return heard.words

    def count(self, sent: int, delivery: Delivery, outcomes: list[str]) -> None:
        """Count a transmission of `sent` packets, its delivery and each word's outcome."""
        self._count(sent, delivery, Heard.of(tuple((None, outcome) for outcome in outcomes)))

    def _count(self, sent: int, delivery: Delivery, heard: Heard) -> None:
        stats = self.stats
        stats.packets_sent += sent
        stats.packets_dropped += delivery.dropped
        stats.packets_delivered += sent - delivery.dropped
        stats.packets_duplicated += delivery.duplicated
        stats.packets_corrupted += delivery.corrupted
        stats.packets_late += delivery.late
        stats.words_sent += len(heard.words)
        stats.words_heard += heard.heard
        stats.words_lost += heard.lost
        stats.words_garbled += heard.garbled


def say(settings: GameSettings, word: int) -> tuple[int, ...]:
    """The packets of a game's word (an utterance, in the compositional scenario)."""
    return encode_utterance(settings.utterance_words(word), settings.radio_vocabularies)


def hear(
    link: RadioLink, settings: GameSettings, packets: tuple[int, ...], *, iteration: int
) -> tuple[int | None, ...]:
    """What a receiver hears of a transmission: each word of the utterance, or None."""
    return link.receive_utterance(
        packets, iteration=iteration, vocabularies=settings.radio_vocabularies
    )
