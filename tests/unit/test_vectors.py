"""The shipped test vectors (schemas/vectors/) are what talkbots computes, and what
docs/protocol.md says: recomputed here from the code, and the random draws once more from the
documented formula alone."""

import json

import pytest

from deploy.experiments.vectors import FOLDER, VECTORS, documents

MASK = (1 << 64) - 1


@pytest.mark.parametrize("name", sorted(VECTORS))
def test_the_shipped_vectors_are_what_talkbots_computes(name):
    shipped = (FOLDER / name).read_text(encoding="utf-8")
    assert shipped == documents()[name], f"stale: run `talkbots vectors` ({name})"


def mix(value: int) -> int:
    """SplitMix64's finaliser, as docs/protocol.md#randomness gives it."""
    z = (value + 0x9E3779B97F4A7C15) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def test_the_random_draws_follow_the_documented_formula():
    for draw in json.loads((FOLDER / "randomness.json").read_text())["draws"]:
        seed_hash = mix(draw["seed"])
        key = mix(draw["robot"])
        key = mix(key ^ (draw["iteration"] & MASK))
        key = mix(key ^ draw["purpose_value"])
        key = mix(key ^ draw["slot"])
        assert f"{seed_hash:016x}" == draw["seed_hash"] and f"{key:016x}" == draw["key"]
        assert (mix(seed_hash ^ key) >> 11) * 2.0**-53 == draw["uniform"]


def test_the_framing_vectors_cover_every_packet_count():
    words = json.loads((FOLDER / "framing.json").read_text())["words"]
    assert {w["packets_per_word"] for w in words} == set(range(1, 9))
    for entry in words:
        packets = entry["packets"]
        assert packets == sorted(set(packets)) and len(packets) == entry["packets_per_word"]
