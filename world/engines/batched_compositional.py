"""The compositional scenario on the batched engine: many seeds at once, holistic or
compositional learners, for sweeps and the report's learning-time figure.

Per seed it makes exactly the choices of the scalar engine (tested against it): the same cue
draws over the training cues, the same noise slots split between a robot's tables, the same
bound-mode word maps. A faultless radio only: with faults, the sweep plays the scalar
engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from agents.brains import LEADER_INDEX, rule_for_robot
from agents.learners import Rule, TableState
from agents.randomness import WORLD, BatchedDecisionSource, Purpose
from schemas.settings import GameSettings
from world.convergence import batched_learning_and_relearning
from world.engines.batched import outcome_logs, task_arrays
from world.lexicon import Table, held_out_success

IntArray = npt.NDArray[np.int64]


def compositional_batchable(settings: GameSettings) -> bool:
    ids = settings.robot_ids
    faultless = all(settings.radio.faults(ids[0], r).faultless for r in ids[1:])
    return settings.scenario == "compositional" and faultless


@dataclass
class Part:
    """One table of every seed, with its rule: rows x choices per seed."""

    rule: Rule
    state: TableState

    @classmethod
    def zeros(cls, rule: Rule, batch: int, *, rows: int, choices: int) -> Part:
        return cls(rule, TableState.zeros(batch, rows=rows, choices=choices))

    @property
    def width(self) -> int:
        return self.rule.noise_width(self.state.choices)

    def choose(self, rows: IntArray, noise: npt.NDArray[np.float64]) -> IntArray:
        return self.rule.choose(self.state, (np.arange(len(rows)), rows), noise)

    def learn(self, rows: IntArray, choice: IntArray, reward: npt.NDArray[np.float64]) -> None:
        self.rule.update(self.state, (np.arange(len(rows)), rows), choice, reward)

    def table(self, seed: int) -> Table:
        return self.state.successes[seed], self.state.tries[seed]


def _bound_map(decisions: BatchedDecisionSource, size: int, part: int) -> IntArray:
    draws = decisions.uniforms(LEADER_INDEX, part, Purpose.WORD_MAP, size)
    return np.argsort(draws, axis=1, kind="stable")[:, :size]


@dataclass
class BatchedCompositionalResult:
    seeds: IntArray
    convergence: IntArray
    relearning: IntArray | None
    #: Per seed, the share of held-out combinations solved (None without held-out cues).
    generalisation: list[float] | None


def play_compositional_batched(
    settings: GameSettings, seeds: IntArray
) -> BatchedCompositionalResult:
    if not compositional_batchable(settings):
        raise ValueError("the batched compositional engine needs the scenario and a clean radio")
    assert settings.composition is not None
    verbs, modifiers = settings.composition
    seeds = np.asarray(seeds, dtype=np.int64)
    batch = len(seeds)
    decisions = BatchedDecisionSource(seeds)
    everyone = np.arange(batch)
    compositional = settings.compositional
    leader, followers, maps = _tables(settings, decisions, batch)
    training = np.array(settings.training_cues, dtype=np.int64)
    tasks = task_arrays(settings)
    iterations = settings.iterations
    cues_log, reinforcement_log = outcome_logs(iterations, batch)

    def say(part: int, choice: IntArray, size: int) -> tuple[IntArray, IntArray]:
        if maps is None:
            return choice % size, choice // size
        return choice, maps[part][everyone, choice]

    leader_width = sum(p.width for p in leader)
    follower_width = [sum(p.width for p in parts) for parts in followers]
    for iteration in range(1, iterations + 1):
        appropriate = tasks[settings.task_at(iteration)]
        draw = decisions.uniform(WORLD, iteration, Purpose.CUE)
        cue = training[np.minimum((draw * len(training)).astype(np.int64), len(training) - 1)]
        noise = _split(
            decisions.uniforms(LEADER_INDEX, iteration, Purpose.CHOICE, leader_width), leader
        )
        if compositional:
            leader_rows = [cue // modifiers, cue % modifiers]
            leader_choices = [
                p.choose(r, n) for p, r, n in zip(leader, leader_rows, noise, strict=True)
            ]
            motion, verb_word = say(0, leader_choices[0], verbs)
            manner, modifier_word = say(1, leader_choices[1], modifiers)
            action, heard = motion * modifiers + manner, [verb_word, modifier_word]
        else:
            leader_rows = [cue]
            leader_choices = [leader[0].choose(cue, noise[0])]
            action, word = say(0, leader_choices[0], settings.n_actions)
            heard = [word]
        correct = action == appropriate[cue, 0]
        follower_choices = []
        for f, parts in enumerate(followers):
            noise = _split(
                decisions.uniforms(f + 1, iteration, Purpose.CHOICE, follower_width[f]), parts
            )
            chosen = [p.choose(r, n) for p, r, n in zip(parts, heard, noise, strict=True)]
            done = chosen[0] * modifiers + chosen[1] if compositional else chosen[0]
            correct &= done == appropriate[cue, f + 1]
            follower_choices.append(chosen)
        reward = correct.astype(np.float64)
        for p, r, c in zip(leader, leader_rows, leader_choices, strict=True):
            p.learn(r, c, reward)
        for parts, chosen in zip(followers, follower_choices, strict=True):
            for p, r, c in zip(parts, heard, chosen, strict=True):
                p.learn(r, c, reward)
        cues_log[iteration - 1] = cue
        reinforcement_log[iteration - 1] = correct

    convergence, relearning = batched_learning_and_relearning(settings, reinforcement_log, cues_log)
    generalisation = _generalisation(settings, leader, followers, maps, batch)
    return BatchedCompositionalResult(seeds, convergence, relearning, generalisation)


Maps = list[IntArray] | None


def _tables(
    settings: GameSettings, decisions: BatchedDecisionSource, batch: int
) -> tuple[list[Part], list[list[Part]], Maps]:
    """Every seed's tables: the leader's and each follower's (a verb and a modifier table
    each, compositional; one table a whole utterance, holistic), and a bound leader's maps."""
    assert settings.composition is not None
    verbs, modifiers = settings.composition
    pair = settings.leader == "pair"
    leader_rule = rule_for_robot(settings, LEADER_INDEX)
    robots = range(1, settings.robots)
    if settings.compositional:
        leader = [
            Part.zeros(leader_rule, batch, rows=verbs, choices=verbs * (verbs if pair else 1)),
            Part.zeros(
                leader_rule, batch, rows=modifiers, choices=modifiers * (modifiers if pair else 1)
            ),
        ]
        followers = [
            [
                Part.zeros(rule_for_robot(settings, f), batch, rows=verbs + 1, choices=verbs),
                Part.zeros(
                    rule_for_robot(settings, f), batch, rows=modifiers + 1, choices=modifiers
                ),
            ]
            for f in robots
        ]
        if pair:
            return leader, followers, None
        return (
            leader,
            followers,
            [_bound_map(decisions, verbs, 0), _bound_map(decisions, modifiers, 1)],
        )
    combos = settings.n_cues
    leader = [Part.zeros(leader_rule, batch, rows=combos, choices=settings.leader_choices)]
    followers = [
        [Part.zeros(rule_for_robot(settings, f), batch, rows=combos + 1, choices=combos)]
        for f in robots
    ]
    return leader, followers, None if pair else [_bound_map(decisions, combos, 0)]


def _split(noise: npt.NDArray[np.float64], parts: list[Part]) -> list[npt.NDArray[np.float64]]:
    """One robot's noise, cut into each of its tables' share."""
    edges = np.cumsum([p.width for p in parts])[:-1]
    return list(np.split(noise, edges, axis=1))


def _generalisation(
    settings: GameSettings,
    leader: list[Part],
    followers: list[list[Part]],
    maps: Maps,
    batch: int,
) -> list[float] | None:
    """Per seed, the share of held-out combinations its learned language solves."""
    if not settings.held_out_cues:
        return None
    ids = settings.robot_ids
    generalisation = []
    for seed in range(batch):
        word_map = None if maps is None else tuple(int(w) for m in maps for w in m[seed])
        solved = held_out_success(
            settings,
            leader=[p.table(seed) for p in leader],
            word_map=word_map,
            followers={
                r: [p.table(seed) for p in parts]
                for r, parts in zip(ids[1:], followers, strict=True)
            },
        )
        generalisation.append(solved or 0.0)
    return generalisation
