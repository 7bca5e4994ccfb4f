"""The radio module: a word goes out as 4-bit packets; frames come back in as words."""

from __future__ import annotations

from schemas.messages import RadioFrame

PACKET_BITS = 4
PACKET_VALUES = 1 << PACKET_BITS


def packets_per_word(words: int) -> int:
    """How many 4-bit packets carry one word of a vocabulary of `words`."""
    count, capacity = 1, PACKET_VALUES
    while capacity < words:
        count += 1
        capacity *= PACKET_VALUES
    return count


def encode_word(word: int, *, words: int) -> tuple[int, ...]:
    """Most significant nibble first."""
    if not 0 <= word < words:
        raise ValueError(f"word {word} is not in the vocabulary 0..{words - 1}")
    nibbles = []
    for _ in range(packets_per_word(words)):
        nibbles.append(word % PACKET_VALUES)
        word //= PACKET_VALUES
    return tuple(reversed(nibbles))


def decode_word(packets: tuple[int, ...], *, words: int) -> int | None:
    """The word a frame carries, or None when it is not a whole word of this vocabulary."""
    if len(packets) != packets_per_word(words):
        return None
    word = 0
    for nibble in packets:
        word = word * PACKET_VALUES + nibble
    return word if word < words else None


def frame(
    run: str, *, iteration: int, sender: str, instance: str, word: int, words: int
) -> RadioFrame:
    return RadioFrame(
        run=run,
        iteration=iteration,
        sender=sender,
        instance=instance,
        packets=encode_word(word, words=words),
    )
