"""What a leader and a follower decide each iteration: the learning core of one robot.

A brain owns its learner table and nothing else: no I/O, no clock. The scalar engine drives
brains directly; a robot process drives the same brains from bus messages, so both make the same
choices for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.learners import Rule, TableLearner, make_rule
from agents.randomness import DecisionSource, Purpose
from schemas.settings import GameSettings, LearnerSettings

LEADER_INDEX = 0


#: The sweep learner's patience is capped so a long chain of followers still moves.
MAX_PATIENCE = 1_000_000


def rule_for_robot(settings: GameSettings, index: int) -> Rule:
    """The rule robot `index` learns with; only the sweep learner depends on the index."""
    learner: LearnerSettings = settings.learner
    return make_rule(
        learner.name,
        z=learner.z,
        formula=learner.formula,
        forgetting=learner.forgetting,
        exploration=learner.exploration,
        patience=min(settings.n_actions ** (settings.robots - 1 - index), MAX_PATIENCE),
        block=settings.n_actions if index == LEADER_INDEX and settings.leader == "pair" else 0,
    )


def decode_pair(choice: int, actions: int) -> tuple[int, int]:
    """Pair mode's choice index -> (action, word); the action varies fastest, so enumerating
    choices in order tries every action before it tries another word."""
    return choice % actions, choice // actions


def bound_word_map(decisions: DecisionSource, *, actions: int, words: int) -> tuple[int, ...]:
    """Bound mode's one-to-one action -> word mapping, drawn once when the run starts."""
    draws = decisions.uniforms(LEADER_INDEX, 0, Purpose.WORD_MAP, words)
    return tuple(int(w) for w in np.argsort(draws, kind="stable")[:actions])


@dataclass(frozen=True)
class LeaderDecision:
    action: int
    word: int
    choice: int


class LeaderBrain:
    """Cue -> (action, word). `pair`: one table row of A x V choices per cue; `bound`: cue ->
    action, the word fixed to the action by a mapping drawn at the start."""

    def __init__(self, settings: GameSettings, decisions: DecisionSource) -> None:
        self.settings = settings
        self.decisions = decisions
        self.learner = TableLearner(
            rule_for_robot(settings, LEADER_INDEX),
            rows=settings.n_cues,
            choices=settings.leader_choices,
        )
        self.word_map = (
            bound_word_map(decisions, actions=settings.n_actions, words=settings.n_words)
            if settings.leader == "bound"
            else None
        )

    def decide(self, iteration: int, cue: int) -> LeaderDecision:
        noise = self.decisions.uniforms(
            LEADER_INDEX, iteration, Purpose.CHOICE, self.learner.noise_width
        )
        choice = self.learner.choose(cue, noise)
        if self.word_map is None:
            action, word = decode_pair(choice, self.settings.n_actions)
            return LeaderDecision(action=action, word=word, choice=choice)
        return LeaderDecision(action=choice, word=self.word_map[choice], choice=choice)

    def learn(self, cue: int, decision: LeaderDecision, reinforcement: int) -> None:
        self.learner.update(cue, decision.choice, reinforcement)


class FollowerBrain:
    """(context, word) -> action: per context, one table row per word and one for silence."""

    def __init__(self, settings: GameSettings, decisions: DecisionSource, *, index: int) -> None:
        if not 1 <= index < settings.robots:
            raise ValueError(f"follower index must be in 1..{settings.robots - 1}, got {index}")
        self.index = index
        self.decisions = decisions
        self.learner = TableLearner(
            rule_for_robot(settings, index),
            rows=settings.follower_rows,
            choices=settings.n_actions,
        )
        self.settings = settings

    def row(self, heard: int | None, context: int = 0) -> int:
        """The table row for what was heard (the word, or silence) in a context."""
        return self.settings.follower_row(heard, context)

    def decide(self, iteration: int, heard: int | None, context: int = 0) -> int:
        noise = self.decisions.uniforms(
            self.index, iteration, Purpose.CHOICE, self.learner.noise_width
        )
        return self.learner.choose(self.row(heard, context), noise)

    def learn(self, row: int, action: int, reinforcement: int) -> None:
        self.learner.update(row, action, reinforcement)
