"""Test vectors, so that a robot written in any language can check itself against talkbots:
the radio's framing (word <-> packets, for every framing size), the counter-based random
draws, and the air's decisions on links with every fault kind on. `talkbots vectors` writes
them to schemas/vectors/; the project's tests recompute them and compare."""

from __future__ import annotations

import json
from math import comb
from pathlib import Path
from typing import Any

from agents.radio import (
    MAX_WORDS,
    PACKET_VALUES,
    RadioLink,
    decode_packets,
    decode_utterance,
    encode_utterance,
    encode_word,
    link_robot,
    packets_per_word,
)
from agents.randomness import WORLD, DecisionSource, Purpose, decision_key, seed_hash, uniform
from schemas.export import write_documents
from schemas.radio import RadioFaults

FOLDER = Path(__file__).resolve().parents[2] / "schemas" / "vectors"


def _vocabularies_by_size() -> list[int]:
    """The first and last vocabulary of every framing size k = 1..8."""
    sizes: list[int] = []
    for k in range(1, PACKET_VALUES // 2 + 1):
        first = 2 if k == 1 else comb(PACKET_VALUES, k - 1) + 1
        sizes += [first, min(comb(PACKET_VALUES, k), MAX_WORDS)]
    return sizes


def framing() -> dict[str, Any]:
    words = []
    for vocabulary in _vocabularies_by_size():
        for word in sorted({0, 1, vocabulary // 2, vocabulary - 1}):
            words.append(
                {
                    "words": vocabulary,
                    "packets_per_word": packets_per_word(vocabulary),
                    "word": word,
                    "packets": list(encode_word(word, words=vocabulary)),
                }
            )
    received = []
    for vocabulary, got in (
        (16, [5]),
        (16, [5, 5]),
        (16, []),
        (120, [3, 9]),
        (120, [9, 3, 9]),
        (120, [9]),
        (120, [1, 2, 3]),
        (120, [14, 15]),
        (17, [0, 2]),
    ):
        decoded, outcome = decode_packets(tuple(got), words=vocabulary)
        received.append({"words": vocabulary, "packets": got, "word": decoded, "outcome": outcome})
    utterances = []
    for vocabularies, spoken in (((3, 2), (2, 1)), ((8, 8), (0, 7)), ((70, 70), (69, 35))):
        said = encode_utterance(spoken, vocabularies)
        utterances.append(
            {
                "vocabularies": list(vocabularies),
                "words": list(spoken),
                "packets": list(said),
                "heard": [w for w, _ in decode_utterance(said, vocabularies)],
            }
        )
    return {
        "about": "docs/protocol.md#framing: a word is k distinct 4-bit values, ascending; "
        "`received` are packet lists as a receiver got them (duplicates, any order)",
        "words": words,
        "received": received,
        "utterances": utterances,
    }


def randomness() -> dict[str, Any]:
    coordinates = [
        (0, 0, 1, Purpose.CHOICE, 0),
        (7, 0, 1, Purpose.CHOICE, 1),
        (7, 1, 250, Purpose.CHOICE, 0),
        (7, WORLD, 3, Purpose.CUE, 0),
        (7, WORLD, 3, Purpose.PLACEMENT, 0),
        (7, 0, 0, Purpose.WORD_MAP, 5),
        (7, link_robot(0, 2), 42, Purpose.RADIO, 9),
        (2**63 - 1, 3, 2**40, Purpose.SENSOR_NOISE, 1),
    ]
    draws = []
    for seed, robot, iteration, purpose, slot in coordinates:
        draws.append(
            {
                "seed": seed,
                "robot": robot,
                "iteration": iteration,
                "purpose": purpose.name,
                "purpose_value": int(purpose),
                "slot": slot,
                "seed_hash": f"{seed_hash(seed):016x}",
                "key": f"{decision_key(robot, iteration, purpose, slot):016x}",
                "uniform": uniform(seed, robot, iteration, purpose, slot),
            }
        )
    return {
        "about": "docs/protocol.md#randomness: 64-bit values in hex; uniform = (bits >> 11) "
        "* 2**-53 with bits = mix(seed_hash ^ key)",
        "purposes": {p.name: int(p) for p in Purpose},
        "world_robot": WORLD,
        "draws": draws,
    }


AIR_FAULTS: dict[str, RadioFaults] = {
    "drop": RadioFaults(drop=0.3),
    "burst": RadioFaults(burst_enter=0.2, burst_leave=0.3, burst_drop=0.9),
    "late": RadioFaults(late=0.3),
    "corrupt": RadioFaults(corrupt=0.3),
    "duplicate": RadioFaults(duplicate=0.4),
    "reorder": RadioFaults(reorder=0.6),
    "all": RadioFaults(
        drop=0.1,
        burst_enter=0.1,
        burst_leave=0.4,
        burst_drop=0.8,
        late=0.1,
        corrupt=0.1,
        duplicate=0.2,
        reorder=0.5,
    ),
}
AIR_ITERATIONS = 12


def air() -> dict[str, Any]:
    links = []
    for name, faults in AIR_FAULTS.items():
        for seed, vocabulary, receiver in ((3, 16, 1), (11, 120, 2)):
            link = RadioLink(faults, DecisionSource(seed), 0, receiver)
            trace = []
            for iteration in range(1, AIR_ITERATIONS + 1):
                word = (iteration * 7) % vocabulary
                sent = encode_word(word, words=vocabulary)
                in_burst_before = link.in_burst
                delivery = link.transmit(sent, iteration=iteration)
                heard, outcome = decode_packets(delivery.packets, words=vocabulary)
                link.count(len(sent), delivery, [outcome])
                trace.append(
                    {
                        "iteration": iteration,
                        "sent": list(sent),
                        "in_burst_before": in_burst_before,
                        "arrived": list(delivery.packets),
                        "heard": heard,
                        "outcome": outcome,
                    }
                )
            links.append(
                {
                    "faults_name": name,
                    "faults": faults.model_dump(),
                    "seed": seed,
                    "sender_index": 0,
                    "receiver_index": receiver,
                    "link_robot": link_robot(0, receiver),
                    "words": vocabulary,
                    "trace": trace,
                    "stats": link.stats.as_dict(),
                }
            )
    return {
        "about": "docs/protocol.md#the-air-and-its-faults: each link's transmissions in "
        "iteration order (its burst state carries over), word = 7 * iteration mod words",
        "links": links,
    }


VECTORS = {"framing.json": framing, "randomness.json": randomness, "air.json": air}


def documents() -> dict[str, str]:
    return {name: json.dumps(make(), indent=1) + "\n" for name, make in VECTORS.items()}


def write_vectors(folder: Path = FOLDER) -> list[Path]:
    return write_documents(folder, documents())
