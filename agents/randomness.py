"""Counter-based randomness: every random decision is a pure function of its coordinates.

A decision is named by (seed, robot, iteration, purpose, slot). Hashing those coordinates with
SplitMix64 gives the same uniform in a scalar run, a batched sweep over thousands of seeds and a
distributed troupe whose robots never share a generator. numpy's own counter-based bit generators
(Philox) are keyed per generator, so they cannot be vectorised over seeds; a 64-bit mix can.
"""

from __future__ import annotations

import enum

import numpy as np
import numpy.typing as npt

_MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_MUL1 = 0xBF58476D1CE4E5B9
_MUL2 = 0x94D049BB133111EB
_TO_UNIT = 2.0**-53

#: Robot index used for the world's own draws (cues, radio faults, physics noise).
WORLD = 0xFFFF


class Purpose(enum.IntEnum):
    """Why a uniform is drawn; part of its coordinates so that draws never collide."""

    CUE = 1
    CHOICE = 2
    WORD_MAP = 3
    RADIO = 4
    SENSOR_NOISE = 5
    PLACEMENT = 6
    #: A population's order of play in an arena's round, and its robots' moves between rounds.
    PAIRING = 7
    MIGRATION = 8


def _mix(value: int) -> int:
    z = (value + _GOLDEN) & _MASK64
    z = ((z ^ (z >> 30)) * _MUL1) & _MASK64
    z = ((z ^ (z >> 27)) * _MUL2) & _MASK64
    return z ^ (z >> 31)


_GOLDEN_U64, _MUL1_U64, _MUL2_U64 = np.uint64(_GOLDEN), np.uint64(_MUL1), np.uint64(_MUL2)
_SHIFTS_U64 = np.uint64(30), np.uint64(27), np.uint64(31)


def _mix_array(value: npt.NDArray[np.uint64]) -> npt.NDArray[np.uint64]:
    # In place after the first sum: on the small arrays of a population's round, numpy's cost
    # is per operation, and a new array per step was a third of it.
    first, second, third = _SHIFTS_U64
    z = value + _GOLDEN_U64
    z ^= z >> first
    z *= _MUL1_U64
    z ^= z >> second
    z *= _MUL2_U64
    z ^= z >> third
    return z


def seed_hash(seed: int) -> int:
    """The hashed seed every decision of a run starts from."""
    if not 0 <= seed <= _MASK64 >> 1:
        raise ValueError(f"seed must be in 0..2**63-1, got {seed}")
    return _mix(seed)


def _call_key(robot: int, iteration: int, purpose: Purpose) -> int:
    """decision_key before its slot: what the slots of one call share."""
    key = _mix(robot)
    key = _mix(key ^ (iteration & _MASK64))
    return _mix(key ^ int(purpose))


def decision_key(robot: int, iteration: int, purpose: Purpose, slot: int) -> int:
    """Hash of the coordinates other than the seed, shared by every seed of a batch."""
    return _mix(_call_key(robot, iteration, purpose) ^ slot)


def uniform(seed: int, robot: int, iteration: int, purpose: Purpose, slot: int = 0) -> float:
    """One uniform in [0, 1) for one decision of one run."""
    bits = _mix(seed_hash(seed) ^ decision_key(robot, iteration, purpose, slot))
    return (bits >> 11) * _TO_UNIT


class DecisionSource:
    """The uniforms of one run (one seed); what a robot process or the scalar engine holds."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self._seed_hash = seed_hash(seed)

    def uniform(self, robot: int, iteration: int, purpose: Purpose, slot: int = 0) -> float:
        bits = _mix(self._seed_hash ^ decision_key(robot, iteration, purpose, slot))
        return (bits >> 11) * _TO_UNIT

    def uniforms(
        self, robot: int, iteration: int, purpose: Purpose, count: int
    ) -> npt.NDArray[np.float64]:
        return np.array(self.uniform_list(robot, iteration, purpose, count), dtype=np.float64)

    def uniform_list(self, robot: int, iteration: int, purpose: Purpose, count: int) -> list[float]:
        """`uniforms` as plain floats, for one robot's one-row decisions: the key's mixes of
        robot, iteration and purpose made once for all the slots, bit for bit `uniform`'s (a
        follower draws every iteration)."""
        key, seed_hash = _call_key(robot, iteration, purpose), self._seed_hash
        return [(_mix(seed_hash ^ _mix(key ^ slot)) >> 11) * _TO_UNIT for slot in range(count)]


class RobotDraws:
    """One run's uniforms for many robots at once, bit for bit DecisionSource's: the robots'
    own part of each key hashed once, and a round's part once for every purpose of the round."""

    def __init__(self, seed: int, robots: npt.ArrayLike) -> None:
        self._seed_hash = np.uint64(seed_hash(seed))
        self._robot_keys = _mix_array(np.asarray(robots, dtype=np.uint64))

    def round_keys(self, iterations: npt.ArrayLike) -> npt.NDArray[np.uint64]:
        """The keys of each iteration (a row each, for an array of them) for each robot."""
        rounds = np.asarray(iterations, dtype=np.uint64)
        return _mix_array(self._robot_keys ^ rounds[..., None])

    def uniforms(
        self, round_keys: npt.NDArray[np.uint64], purpose: Purpose, slot: int = 0
    ) -> npt.NDArray[np.float64]:
        key = _mix_array(round_keys ^ np.uint64(int(purpose)))
        key = _mix_array(key ^ np.uint64(slot))
        bits = _mix_array(key ^ self._seed_hash)
        return (bits >> np.uint64(11)).astype(np.float64) * _TO_UNIT


class BatchedDecisionSource:
    """The uniforms of many runs at once: one row per seed, bit-identical to DecisionSource."""

    def __init__(self, seeds: npt.NDArray[np.int64]) -> None:
        self.seeds = np.asarray(seeds, dtype=np.int64)
        self._seed_hashes = np.array([seed_hash(int(s)) for s in self.seeds], dtype=np.uint64)

    def uniform(
        self, robot: int, iteration: int, purpose: Purpose, slot: int = 0
    ) -> npt.NDArray[np.float64]:
        key = np.uint64(decision_key(robot, iteration, purpose, slot))
        bits = _mix_array(self._seed_hashes ^ key)
        return (bits >> np.uint64(11)).astype(np.float64) * _TO_UNIT

    def uniform_grid(
        self,
        seed_rows: npt.NDArray[np.intp],
        robots: npt.NDArray[np.int64],
        iteration: int,
        purpose: Purpose,
        slots: npt.NDArray[np.int64],
    ) -> npt.NDArray[np.float64]:
        """The uniforms of many decisions at once: for each element, that of seed row
        seed_rows[i], robot robots[i], slot slots[i] (the three broadcast together)."""
        key = _mix_array(robots.astype(np.uint64))
        key = _mix_array(key ^ np.uint64(iteration & _MASK64))
        key = _mix_array(key ^ np.uint64(int(purpose)))
        key = _mix_array(key ^ slots.astype(np.uint64))
        bits = _mix_array(self._seed_hashes[seed_rows] ^ key)
        return (bits >> np.uint64(11)).astype(np.float64) * _TO_UNIT

    def uniforms(
        self, robot: int, iteration: int, purpose: Purpose, count: int
    ) -> npt.NDArray[np.float64]:
        """Shape (seeds, count)."""
        columns = [self.uniform(robot, iteration, purpose, slot) for slot in range(count)]
        return np.stack(columns, axis=1) if columns else np.zeros((len(self.seeds), 0))
