"""What a leader and a follower decide each iteration: the learning core of one robot.

A brain owns its learner table and nothing else: no I/O, no clock. The scalar engine drives
brains directly; a robot process drives the same brains from bus messages, so both make the same
choices for the same seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.learners import Rule
from agents.radio import utterance_packets
from agents.randomness import DecisionSource, Purpose
from agents.rules import make_rule
from agents.table import TableLearner
from schemas.learner_settings import STRUCTURED_LEARNERS, LearnerSettings
from schemas.settings import GameSettings

LEADER_INDEX = 0
#: The odometer leaves a choice that succeeded only after so many failures in a row that the
#: radio alone would cause them less often than this, per try.
SPURIOUS_BREAK_CHANCE = 1e-6
MAX_HOLD = 64


def rule_for_robot(settings: GameSettings, index: int) -> Rule:
    """The rule robot `index` learns with; the enumerating learners depend on the index."""
    learner: LearnerSettings = settings.learner
    hold = radio_hold(settings)
    # The compositional scenario's two learners differ in their tables, not in their rule.
    return make_rule(
        "ie" if learner.name in STRUCTURED_LEARNERS else learner.name,
        z=learner.z,
        formula=learner.formula,
        forgetting=learner.forgetting,
        exploration=learner.exploration,
        level=settings.robots - 1 - index,
        robots=settings.robots,
        actions=settings.n_actions,
        block=settings.n_actions if index == LEADER_INDEX and settings.leader == "pair" else 0,
        # A follower holds one failure longer: the leader's recalling a pair charges the
        # pair's word once (docs/learners.md).
        hold=hold if index == LEADER_INDEX else hold + 1,
    )


def radio_hold(settings: GameSettings) -> int:
    """Failures in a row that end a choice that succeeded: 1 on a perfect radio; on a faulty
    one, enough that the radio's own faults (the game's fault settings: what a robot knows of
    its hardware) end it less often than SPURIOUS_BREAK_CHANCE."""
    packets = utterance_packets(settings.radio_vocabularies)
    fine = 1.0
    for follower in settings.robot_ids[1:]:
        faults = settings.radio.faults(settings.leader_id, follower)
        burst = faults.burst_enter / (faults.burst_enter + faults.burst_leave or 1.0)
        lost = faults.drop + faults.late + faults.corrupt + burst * faults.burst_drop
        fine *= (1.0 - min(lost, 1.0)) ** packets
    failing = 1.0 - fine
    if failing <= 0.0:
        return 1
    if failing >= 1.0:
        return MAX_HOLD
    return min(MAX_HOLD, max(1, math.ceil(math.log(SPURIOUS_BREAK_CHANCE) / math.log(failing))))


def decode_pair(choice: int, actions: int) -> tuple[int, int]:
    """Pair mode's choice index -> (action, word); the action varies fastest, so enumerating
    choices in order tries every action before it tries another word."""
    return choice % actions, choice // actions


def bound_word_map(
    decisions: DecisionSource, *, actions: int, words: int, part: int = 0
) -> tuple[int, ...]:
    """Bound mode's one-to-one action -> word mapping, drawn once when the run starts (one per
    part of an utterance: the part takes the place of the iteration in the draw)."""
    draws = decisions.uniforms(LEADER_INDEX, part, Purpose.WORD_MAP, words)
    return tuple(int(w) for w in np.argsort(draws, kind="stable")[:actions])


def learned_choice(
    successes: np.ndarray | list[float], tries: np.ndarray | list[float]
) -> int | None:
    """The choice a table has learned for one row: the best success rate among tried choices,
    more successes breaking ties (the first of equals); None while nothing in the row has ever
    succeeded."""
    # On plain floats, the same IEEE arithmetic: a row holds a few choices, and numpy's cost
    # per call was 50 us a row here against 4 (a population's summary measures every robot's
    # rows after every round: 13 of 17 s for 2,000 rounds of 32 robots).
    scores = successes if isinstance(successes, list) else successes.tolist()
    counts = tries if isinstance(tries, list) else tries.tolist()
    if not any(x > 0 for x in scores):
        return None
    rate = [x / n if n > 0 else -1.0 for x, n in zip(scores, counts, strict=True)]
    top = max(rate) - 1e-12
    best = [i for i, r in enumerate(rate) if r >= top]
    return max(best, key=scores.__getitem__)


def robot_table(settings: GameSettings, index: int, *, rows: int) -> TableLearner:
    """Robot `index`'s one table: a row per input, a column per choice (the leader's pairs or
    actions, a follower's actions)."""
    choices = settings.leader_choices if index == LEADER_INDEX else settings.n_actions
    return TableLearner(rule_for_robot(settings, index), rows=rows, choices=choices)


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
        self.learner = robot_table(settings, LEADER_INDEX, rows=settings.n_cues)
        self.word_map = (
            bound_word_map(decisions, actions=settings.n_actions, words=settings.n_words)
            if settings.leader == "bound"
            else None
        )

    def decide(self, iteration: int, cue: int) -> LeaderDecision:
        noise = self.decisions.uniform_list(
            LEADER_INDEX, iteration, Purpose.CHOICE, self.learner.noise_width
        )
        choice = self.learner.choose(cue, noise)
        if self.word_map is None:
            action, word = decode_pair(choice, self.settings.n_actions)
            return LeaderDecision(action=action, word=word, choice=choice)
        return LeaderDecision(action=choice, word=self.word_map[choice], choice=choice)

    def learn(self, cue: int, decision: LeaderDecision, reinforcement: int) -> None:
        self.learner.update(cue, decision.choice, reinforcement)

    @property
    def tables(self) -> tuple[TableLearner, ...]:
        return (self.learner,)


class FollowerBrain:
    """(context, word) -> action: per context, one table row per word and one for silence."""

    def __init__(self, settings: GameSettings, decisions: DecisionSource, *, index: int) -> None:
        if not 1 <= index < settings.robots:
            raise ValueError(f"follower index must be in 1..{settings.robots - 1}, got {index}")
        self.index = index
        self.decisions = decisions
        self.learner = robot_table(settings, index, rows=settings.follower_rows)
        self.settings = settings

    def row(self, heard: tuple[int | None, ...], context: int = 0) -> int:
        """The table row for the words heard (the utterance, or silence) in a context."""
        return self.settings.follower_row(self.settings.utterance(heard), context)

    def decide(self, iteration: int, row: int) -> int:
        noise = self.decisions.uniform_list(
            self.index, iteration, Purpose.CHOICE, self.learner.noise_width
        )
        return self.learner.choose(row, noise)

    def learn(self, row: int, action: int, reinforcement: int) -> None:
        self.learner.update(row, action, reinforcement)

    @property
    def tables(self) -> tuple[TableLearner, ...]:
        return (self.learner,)


def make_leader(settings: GameSettings, decisions: DecisionSource) -> Leader:
    if settings.compositional:
        return CompositionalLeaderBrain(settings, decisions)
    return LeaderBrain(settings, decisions)


def make_follower(settings: GameSettings, decisions: DecisionSource, *, index: int) -> Follower:
    if settings.compositional:
        return CompositionalFollowerBrain(settings, decisions, index=index)
    return FollowerBrain(settings, decisions, index=index)


def _split_noise(noise: np.ndarray, first: TableLearner) -> tuple[np.ndarray, np.ndarray]:
    return noise[: first.noise_width], noise[first.noise_width :]


class CompositionalLeaderBrain:
    """Learns each concept once: a verb table (verb cue -> motion and verb word) and a modifier
    table (manner cue -> speed and modifier word); an utterance is the two words in order.

    One reinforcement, for the whole utterance, updates both tables: a right verb said with a
    wrong modifier fails, but the right verb still succeeds more often than a wrong one.
    """

    def __init__(self, settings: GameSettings, decisions: DecisionSource) -> None:
        assert settings.composition is not None
        self.settings = settings
        self.decisions = decisions
        self.verbs, self.modifiers = settings.composition
        pair = settings.leader == "pair"
        rule = rule_for_robot(settings, LEADER_INDEX)
        self.verb_table = TableLearner(
            rule, rows=self.verbs, choices=self.verbs * (self.verbs if pair else 1)
        )
        self.modifier_table = TableLearner(
            rule, rows=self.modifiers, choices=self.modifiers * (self.modifiers if pair else 1)
        )
        self.part_maps = (
            (
                bound_word_map(decisions, actions=self.verbs, words=self.verbs, part=0),
                bound_word_map(decisions, actions=self.modifiers, words=self.modifiers, part=1),
            )
            if not pair
            else None
        )

    @property
    def word_map(self) -> tuple[int, ...] | None:
        """Bound mode: the verb map followed by the modifier map."""
        return None if self.part_maps is None else self.part_maps[0] + self.part_maps[1]

    @property
    def tables(self) -> tuple[TableLearner, ...]:
        return (self.verb_table, self.modifier_table)

    def _part(self, part: int, choice: int) -> tuple[int, int]:
        """A part's choice -> (action part, word)."""
        size = (self.verbs, self.modifiers)[part]
        if self.part_maps is None:
            return decode_pair(choice, size)
        return choice, self.part_maps[part][choice]

    def decide(self, iteration: int, cue: int) -> LeaderDecision:
        width = self.verb_table.noise_width + self.modifier_table.noise_width
        noise = self.decisions.uniforms(LEADER_INDEX, iteration, Purpose.CHOICE, width)
        verb_noise, modifier_noise = _split_noise(noise, self.verb_table)
        verb_cue, manner_cue = divmod(cue, self.modifiers)
        verb_choice = self.verb_table.choose(verb_cue, verb_noise)
        modifier_choice = self.modifier_table.choose(manner_cue, modifier_noise)
        motion, verb_word = self._part(0, verb_choice)
        manner, modifier_word = self._part(1, modifier_choice)
        return LeaderDecision(
            action=motion * self.modifiers + manner,
            word=verb_word * self.modifiers + modifier_word,
            choice=verb_choice * self.modifier_table.state.choices + modifier_choice,
        )

    def learn(self, cue: int, decision: LeaderDecision, reinforcement: int) -> None:
        verb_cue, manner_cue = divmod(cue, self.modifiers)
        verb_choice, modifier_choice = divmod(decision.choice, self.modifier_table.state.choices)
        self.verb_table.update(verb_cue, verb_choice, reinforcement)
        self.modifier_table.update(manner_cue, modifier_choice, reinforcement)


class CompositionalFollowerBrain:
    """A verb table (verb word or silence -> motion) and a modifier table (modifier word or
    silence -> speed); its row is the pair of the two tables' rows."""

    def __init__(self, settings: GameSettings, decisions: DecisionSource, *, index: int) -> None:
        assert settings.composition is not None
        if not 1 <= index < settings.robots:
            raise ValueError(f"follower index must be in 1..{settings.robots - 1}, got {index}")
        self.index = index
        self.settings = settings
        self.decisions = decisions
        self.verbs, self.modifiers = settings.composition
        rule = rule_for_robot(settings, index)
        self.verb_table = TableLearner(rule, rows=self.verbs + 1, choices=self.verbs)
        self.modifier_table = TableLearner(rule, rows=self.modifiers + 1, choices=self.modifiers)

    @property
    def tables(self) -> tuple[TableLearner, ...]:
        return (self.verb_table, self.modifier_table)

    def row(self, heard: tuple[int | None, ...], context: int = 0) -> int:
        verb, modifier = heard
        verb_row = self.verbs if verb is None else verb
        modifier_row = self.modifiers if modifier is None else modifier
        return verb_row * (self.modifiers + 1) + modifier_row

    def decide(self, iteration: int, row: int) -> int:
        width = self.verb_table.noise_width + self.modifier_table.noise_width
        noise = self.decisions.uniforms(self.index, iteration, Purpose.CHOICE, width)
        verb_noise, modifier_noise = _split_noise(noise, self.verb_table)
        verb_row, modifier_row = divmod(row, self.modifiers + 1)
        motion = self.verb_table.choose(verb_row, verb_noise)
        manner = self.modifier_table.choose(modifier_row, modifier_noise)
        return motion * self.modifiers + manner

    def learn(self, row: int, action: int, reinforcement: int) -> None:
        verb_row, modifier_row = divmod(row, self.modifiers + 1)
        motion, manner = divmod(action, self.modifiers)
        self.verb_table.update(verb_row, motion, reinforcement)
        self.modifier_table.update(modifier_row, manner, reinforcement)


Leader = LeaderBrain | CompositionalLeaderBrain
Follower = FollowerBrain | CompositionalFollowerBrain
LEADER_BRAINS = (LeaderBrain, CompositionalLeaderBrain)


def table_memory(brain: Leader | Follower) -> dict[str, int]:
    """What a brain's tables hold: cells, and bytes of every array its rule keeps."""
    return {
        "table_cells": sum(t.state.rows * t.state.choices for t in brain.tables),
        "bytes": sum(t.table_bytes() for t in brain.tables),
    }
