"""The batched engine: many seeds of one game at once, as numpy arrays.

Per seed it makes exactly the choices of the scalar engine: the same rules (written over arrays),
the same counter-based uniforms, the same iteration order. Tested against the scalar engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np
import numpy.typing as npt

from agents.brains import LEADER_INDEX, rule_for_robot
from agents.learners import TableState
from agents.radio import DRAWS_PER_PACKET, PACKET_BITS, PACKET_VALUES, encode_word, link_robot
from agents.randomness import WORLD, BatchedDecisionSource, Purpose
from schemas.radio import RadioFaults
from schemas.settings import GameSettings
from schemas.task import Task
from world.convergence import batched_learning_and_relearning, batched_relapses
from world.model import needs_physics

#: COMBINATIONS[v, i] = C(v, i), for ranking sets of packet values.
COMBINATIONS = np.array(
    [[comb(v, i) for i in range(PACKET_VALUES + 1)] for v in range(PACKET_VALUES)], dtype=np.int64
)

IntArray = npt.NDArray[np.int64]


def task_arrays(settings: GameSettings) -> dict[Task, npt.NDArray[np.int64]]:
    """Each task of the game (the first, and the one after a change) as an array, cues x
    robots."""
    tasks = {settings.first_task, settings.task_at(settings.iterations)}
    return {task: np.array(task.appropriate, dtype=np.int64) for task in tasks}


def outcome_logs(iterations: int, batch: int) -> tuple[IntArray, npt.NDArray[np.bool_]]:
    """The cue and the reinforcement of every iteration of every seed, to fill in."""
    return np.zeros((iterations, batch), dtype=np.int64), np.zeros((iterations, batch), dtype=bool)


@dataclass
class BatchedResult:
    seeds: IntArray
    # Shape (iterations, seeds) each; follower_actions (iterations, seeds, robots - 1).
    cues: npt.NDArray[np.int64]
    reinforcements: npt.NDArray[np.bool_]
    leader_actions: npt.NDArray[np.int64] | None
    words: npt.NDArray[np.int64] | None
    follower_actions: npt.NDArray[np.int64] | None
    #: (iterations, seeds, robots - 1): the word each follower decoded, -1 for nothing whole.
    heard: npt.NDArray[np.int64] | None
    convergence: IntArray
    relearning: IntArray | None
    #: Per seed, failures after it first converged (counted only without a task change).
    relapses: IntArray | None = None


def batchable(settings: GameSettings) -> bool:
    """The batched engine plays the paper's game (whose world needs no bodies)."""
    return settings.scenario == "paper" and not needs_physics(settings)


def batched_air(
    faults: RadioFaults,
    decisions: BatchedDecisionSource,
    robot: int,
    iteration: int,
    packets: IntArray,
    in_burst: npt.NDArray[np.bool_],
    *,
    words: int,
) -> IntArray:
    """RadioLink.transmit and decode_packets over seeds: the decoded word per seed, -1 for
    nothing whole. Updates `in_burst` in place. Duplicates and reordering change only counts."""
    batch, k = packets.shape
    arrived = packets.copy()
    present = np.ones((batch, k), dtype=bool)
    for position in range(k):
        base = position * DRAWS_PER_PACKET
        switch = np.where(in_burst, faults.burst_leave, faults.burst_enter)
        in_burst ^= decisions.uniform(robot, iteration, Purpose.RADIO, base) < switch
        lost = in_burst & (
            decisions.uniform(robot, iteration, Purpose.RADIO, base + 1) < faults.burst_drop
        )
        lost |= decisions.uniform(robot, iteration, Purpose.RADIO, base + 2) < faults.drop
        lost |= decisions.uniform(robot, iteration, Purpose.RADIO, base + 3) < faults.late
        flip = ~lost & (
            decisions.uniform(robot, iteration, Purpose.RADIO, base + 4) < faults.corrupt
        )
        bit = np.minimum(
            (decisions.uniform(robot, iteration, Purpose.RADIO, base + 5) * PACKET_BITS).astype(
                np.int64
            ),
            PACKET_BITS - 1,
        )
        arrived[:, position] = np.where(
            flip, arrived[:, position] ^ (1 << bit), arrived[:, position]
        )
        present[:, position] = ~lost
    values = np.sort(np.where(present, arrived, -1), axis=1)
    fresh = values >= 0
    fresh[:, 1:] &= values[:, 1:] != values[:, :-1]
    whole = fresh.sum(axis=1) == k
    rank = np.zeros(batch, dtype=np.int64)
    for position in range(k):
        rank += COMBINATIONS[np.maximum(values[:, position], 0), position + 1]
    return np.where(whole & (rank < words), rank, -1)


def _bound_word_map(settings: GameSettings, decisions: BatchedDecisionSource) -> IntArray | None:
    """A bound leader's word for each action, per seed (None: a pair leader chooses words)."""
    if settings.leader != "bound":
        return None
    draws = decisions.uniforms(LEADER_INDEX, 0, Purpose.WORD_MAP, settings.n_words)
    return np.argsort(draws, axis=1, kind="stable")[:, : settings.n_actions]


class _Recording:
    """Every choice of every seed, by iteration, to hold the engine to the scalar one seed by
    seed (sweeps record none: iterations 0)."""

    def __init__(self, iterations: int, batch: int, followers: int) -> None:
        self.leader_actions = np.zeros((iterations, batch), dtype=np.int64)
        self.words = np.zeros_like(self.leader_actions)
        self.follower_actions = np.zeros((iterations, batch, followers), dtype=np.int64)
        self.heard = np.zeros_like(self.follower_actions)

    def write(
        self,
        iteration: int,
        leader_action: IntArray,
        word: IntArray,
        follower_actions: IntArray,
        heard: IntArray,
    ) -> None:
        at = iteration - 1
        self.leader_actions[at], self.words[at] = leader_action, word
        self.follower_actions[at], self.heard[at] = follower_actions, heard


class _Air:
    """The air between the leader and each follower, for every seed at once."""

    def __init__(self, settings: GameSettings, decisions: BatchedDecisionSource, batch: int):
        ids = settings.robot_ids
        self.settings, self.decisions = settings, decisions
        self.faults = [settings.radio.faults(ids[0], follower) for follower in ids[1:]]
        self.in_burst = np.zeros((len(self.faults), batch), dtype=bool)
        words = settings.n_words
        self.codebook = np.array(
            [encode_word(w, words=words) for w in range(words)], dtype=np.int64
        )

    def heard_row(self, follower: int, iteration: int, word: IntArray) -> IntArray:
        """The table row follower (0-based) hears the leader's word in: the word, or silence."""
        faults = self.faults[follower]
        if faults.faultless:
            return word
        heard = batched_air(
            faults,
            self.decisions,
            link_robot(0, follower + 1),
            iteration,
            self.codebook[word],
            self.in_burst[follower],
            words=self.settings.n_words,
        )
        return np.where(heard < 0, self.settings.silence_row, heard)


def play_batched(settings: GameSettings, seeds: IntArray, *, record: bool = False) -> BatchedResult:
    """Play `settings` once per seed (settings.seed is ignored).

    The paper's scenario only: where the world's bodies decide the outcome, each seed needs its
    own physics, and deploy.experiments.sweep plays them on the scalar engine instead.
    """
    if not batchable(settings):
        raise ValueError(
            f"the batched engine cannot play scenario {settings.scenario} "
            "(its outcome depends on physics)"
        )
    seeds = np.asarray(seeds, dtype=np.int64)
    batch = len(seeds)
    decisions = BatchedDecisionSource(seeds)
    cues_n, actions_n = settings.n_cues, settings.n_actions
    followers_n = settings.robots - 1
    all_seeds = np.arange(batch)
    leader_rule = rule_for_robot(settings, LEADER_INDEX)
    follower_rules = [rule_for_robot(settings, f + 1) for f in range(followers_n)]
    leader = TableState.zeros(batch, rows=cues_n, choices=settings.leader_choices)
    followers = [
        TableState.zeros(batch, rows=settings.follower_rows, choices=actions_n)
        for _ in follower_rules
    ]
    air = _Air(settings, decisions, batch)
    word_map = _bound_word_map(settings, decisions)

    tasks = task_arrays(settings)
    iterations = settings.iterations
    cues_log, reinforcement_log = outcome_logs(iterations, batch)
    recording = _Recording(iterations if record else 0, batch, followers_n)
    leader_width = leader_rule.noise_width(settings.leader_choices)
    follower_width = [rule.noise_width(actions_n) for rule in follower_rules]
    follower_actions = np.empty((batch, followers_n), dtype=np.int64)
    heard_rows = np.empty((batch, followers_n), dtype=np.int64)
    clean_log = np.ones((iterations, batch), dtype=bool)

    for iteration in range(1, iterations + 1):
        appropriate = tasks[settings.task_at(iteration)]
        cue_draw = decisions.uniform(WORLD, iteration, Purpose.CUE)
        cue = np.minimum((cue_draw * cues_n).astype(np.int64), cues_n - 1)
        noise = decisions.uniforms(LEADER_INDEX, iteration, Purpose.CHOICE, leader_width)
        choice = leader_rule.choose(leader, (all_seeds, cue), noise)
        if word_map is None:
            leader_action, word = choice % actions_n, choice // actions_n
        else:
            leader_action, word = choice, word_map[all_seeds, choice]
        correct = leader_action == appropriate[cue, 0]
        for f, rule in enumerate(follower_rules):
            heard_rows[:, f] = air.heard_row(f, iteration, word)
            noise = decisions.uniforms(f + 1, iteration, Purpose.CHOICE, follower_width[f])
            action = rule.choose(followers[f], (all_seeds, heard_rows[:, f]), noise)
            follower_actions[:, f] = action
            correct &= action == appropriate[cue, f + 1]
        clean_log[iteration - 1] = np.all(heard_rows == word[:, None], axis=1)
        reward = correct.astype(np.float64)
        leader_rule.update(leader, (all_seeds, cue), choice, reward)
        for f, rule in enumerate(follower_rules):
            rule.update(followers[f], (all_seeds, heard_rows[:, f]), follower_actions[:, f], reward)
        cues_log[iteration - 1] = cue
        reinforcement_log[iteration - 1] = correct
        if record:
            heard = np.where(heard_rows == settings.silence_row, -1, heard_rows)
            recording.write(iteration, leader_action, word, follower_actions, heard)

    convergence, relearning = batched_learning_and_relearning(
        settings, reinforcement_log, cues_log, clean=clean_log
    )
    return BatchedResult(
        seeds=seeds,
        cues=cues_log,
        reinforcements=reinforcement_log,
        leader_actions=recording.leader_actions if record else None,
        words=recording.words if record else None,
        follower_actions=recording.follower_actions if record else None,
        heard=recording.heard if record else None,
        convergence=convergence,
        relearning=relearning,
        relapses=None
        if settings.task_change_at is not None
        else batched_relapses(
            reinforcement_log,
            cues_log,
            n_cues=cues_n,
            clean=clean_log,
            never_cued=frozenset(settings.held_out_cues),
        ),
    )
