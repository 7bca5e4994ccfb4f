"""Ours: learners that enumerate the joint choices instead of estimating them.

The task's reinforcement is deterministic (the radio aside): one failure of a joint choice says
it is wrong for that cue, one success that it is right. So the robots of a troupe can search the
joint space as the digits of an odometer, without repeating a combination and without talking:
the fastest follower changes its action at every failure of a row, the next robot every A
failures, ..., the leader every A^(R-1). All of it is written over arrays of any leading shape,
as the rules of agents/learners.py are, so the scalar and the batched engine agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from agents.learners import FloatArray, Index, IntArray, Rule, TableState, select_best

#: TableState.phase of a row: searching (never succeeded, or searching afresh), holding a choice
#: that succeeded, or searching again after that choice failed (the task changed).
SEARCHING, HOLDING, RELEARNING = 0, 1, 2


@dataclass(frozen=True)
class Sweep(Rule):
    """Ours: enumerate each row's choices in a fixed cyclic order, an odometer across robots.

    A row keeps its choice while it succeeds and moves to the next one after `patience` failures
    in a row. Robots further up the chain are more patient (the last follower 1, the one before
    it A, ..., the leader A^(R-1)), so while the leader holds one (action, word) the followers
    run through all their actions for that word: the joint space is searched without repeats.

    Choices come in blocks of `block` (the leader's actions for one word); a fresh row r starts
    in block r, so different cues start on different words and do not fight over one follower
    row. A choice that has succeeded is proven: it takes `patience * choices` failures to leave,
    so another row's search cannot shake it loose, yet a changed task is still relearned.
    """

    name: ClassVar[str] = "sweep"
    summary: ClassVar[str] = "cyclic enumeration, patience grows up the chain (ours, first round)"
    patience: int = 1
    block: int = 0

    def choose(self, state: TableState, index: Index, noise: FloatArray) -> IntArray:
        choices = state.choices
        block = self.block or choices
        fresh = np.sum(state.tries[index], axis=-1) == 0
        row = np.asarray(index[-1])
        first_block = (row % (choices // block)) * block
        offset = np.minimum((noise[..., -1] * block).astype(np.int64), block - 1)
        return np.where(fresh, first_block + offset, state.current[index]).astype(np.int64)

    def update(
        self, state: TableState, index: Index, choice: IntArray, reinforcement: FloatArray
    ) -> None:
        super().update(state, index, choice, reinforcement)
        strikes = np.where(reinforcement > 0, 0, state.strikes[index] + 1)
        proven = state.successes[(*index, choice)] > 0
        patience = np.where(proven, self.patience * state.choices, self.patience)
        shift = strikes >= patience
        state.current[index] = np.where(shift, (choice + 1) % state.choices, choice)
        state.strikes[index] = np.where(shift, 0, strikes)


@dataclass(frozen=True)
class Odometer(Rule):
    """Ours: the joint search without repeats, a mutual-exclusivity bias, and relearning that
    starts from what is known. docs/learners.md tells the whole story.

    `level` is the robot's digit (0: the last follower, robots-1: the leader), `actions` A the
    values of one digit. `block` (pair leader: A) groups the choices by word: a row keeps its
    word while it runs through the actions. `hold` failures in a row end a proven choice (more
    than one when the radio can fail). Only the leader recalls and avoids other cues' actions.
    """

    name: ClassVar[str] = "odometer"
    summary: ClassVar[str] = "joint enumeration, no repeats; recalls known pairs on a change (ours)"
    level: int = 0
    robots: int = 2
    actions: int = 2
    block: int = 0
    hold: int = 1
    #: A^level, capped: how many failures of a row each value of this digit is held for.
    patience: int = 1
    #: A^robots, capped: one pass over the joint space.
    cycle: int = 4

    def noise_width(self, choices: int) -> int:
        return 2  # where a new row starts: its word, its first action

    @property
    def leads(self) -> bool:
        return self.level == self.robots - 1

    def _values(self, state: TableState) -> int:
        """The values of this robot's digit: the actions for one word, or the whole row."""
        return self.block or state.choices

    # -- the schedule -------------------------------------------------------------------------
    def _offset(self, n: IntArray, values: int) -> IntArray:
        """How far from its held value this digit is after n failures since the held joint
        choice first failed: the hold's repeats, then one digit at a time (the leader first),
        then the whole odometer."""
        a, level = self.actions, self.level
        m = n - self.hold
        single = m // max(a - 1, 1)
        alone = np.where(self.robots - 1 - single == level, m % max(a - 1, 1) + 1, 0)
        odometer = ((m - self.robots * (a - 1)) // self.patience) % values
        in_single = (m >= 0) & (single < self.robots)
        return np.where(m < 0, 0, np.where(in_single, alone, odometer)).astype(np.int64)

    def _scheduled(self, held: IntArray, n: IntArray, values: int) -> IntArray:
        return (held // values) * values + (held % values + self._offset(n, values)) % values

    def _relearning_length(self) -> int:
        return self.hold + self.robots * (self.actions - 1) + self.cycle

    # -- the robot's other rows ---------------------------------------------------------------
    def _others(self, state: TableState, index: Index) -> np.ndarray:
        others: np.ndarray = np.arange(state.rows) != np.asarray(index[-1])[..., None]
        return others

    def _claimed(self, state: TableState, index: Index) -> np.ndarray:
        """Per action, whether another row holds a choice with it (..., actions): the leader
        tries those last (one cue, one action, as long as the task allows)."""
        robot = index[:-1]
        holding = (state.phase[robot] == HOLDING) & self._others(state, index)
        actions = state.current[robot] % self._values(state)
        values = np.arange(self._values(state))
        claimed: np.ndarray = np.any(holding[..., None] & (actions[..., None] == values), axis=-2)
        return claimed

    def _next_action(
        self, state: TableState, index: Index, word: IntArray, start: IntArray
    ) -> IntArray:
        """The first action from `start` on, cyclically, not yet tried in this pass of the
        word, the leader preferring actions no other cue holds."""
        a = self._values(state)
        values = np.arange(a)
        tried = np.take_along_axis(state.visited[index], word[..., None] * a + values, axis=-1)
        claimed = self._claimed(state, index) if self.leads else np.zeros_like(tried)
        distance = (values - start[..., None]) % a
        key = np.where(tried, 3 * a, np.where(claimed, a, 0)) + distance
        action: IntArray = (word * a + np.argmin(key, axis=-1)).astype(np.int64)
        return action

    def _recall(self, state: TableState, index: Index) -> tuple[np.ndarray, IntArray]:
        """A relearning leader's next recalled pair: one another cue succeeded with, not tried
        since the break. A word no other cue uses first; a word in use once right at the break
        (unless its cue succeeded since) and again after the leader's own actions."""
        robot, a = index[:-1], self._values(state)
        choices = state.choices
        values = np.arange(choices)
        others = self._others(state, index)
        succeeded = np.any((state.successes[robot] > 0) & others[..., None], axis=-2)
        held = state.current[index]
        started = (np.sum(state.tries[robot], axis=-1) > 0) & others
        words = state.current[robot] // a
        used = np.any(started[..., None] & (words[..., None] == values // a), axis=-2)
        live = np.any(
            (
                (state.phase[robot] == HOLDING)
                & others
                & (state.succeeded_at[robot] > state.broken_at[index][..., None])
            )[..., None]
            & (state.current[robot][..., None] == values),
            axis=-2,
        )
        n = state.strikes[index][..., None]
        open_ = succeeded & (values != held[..., None]) & ~state.visited[index]
        at_break, after_own = n == self.hold, n == self.hold + a - 1
        allowed = open_ & (n >= self.hold) & (~used | (at_break & ~live) | after_own)
        key = np.where(allowed, np.where(used, choices, 0) + values, 3 * choices)
        pick = np.argmin(key, axis=-1).astype(np.int64)
        return np.any(allowed, axis=-1) & (state.phase[index] == RELEARNING), pick

    # -- the rule -----------------------------------------------------------------------------
    def choose(self, state: TableState, index: Index, noise: FloatArray) -> IntArray:
        held, phase = state.current[index], state.phase[index]
        scheduled = self._scheduled(held, state.strikes[index], self._values(state))
        choice = np.where(phase == RELEARNING, scheduled, held)
        if self.leads and self.block and np.any(phase == RELEARNING):
            recalling, recalled = self._recall(state, index)
            choice = np.where(recalling, recalled, choice)
        unstarted = np.sum(state.tries[index], axis=-1) == 0
        if np.any(unstarted):
            choice = np.where(unstarted, self._start(state, index, noise), choice)
        return choice.astype(np.int64)

    def _word_uses(self, state: TableState, index: Index) -> IntArray:
        """How many of the robot's other started rows use each word (..., words)."""
        a, robot = self._values(state), index[:-1]
        started = (np.sum(state.tries[robot], axis=-1) > 0) & self._others(state, index)
        in_use = state.current[robot] // a
        words = np.arange(state.choices // a)
        uses: IntArray = np.sum(started[..., None] & (in_use[..., None] == words), axis=-2)
        return uses

    def _start(self, state: TableState, index: Index, noise: FloatArray) -> IntArray:
        """A row's first choice: the word fewest other rows use (a pair leader), then a random
        action, the leader skipping actions other cues hold."""
        a = self._values(state)
        words = state.choices // a
        word = np.zeros(np.shape(index[-1]), dtype=np.int64)
        if self.block and words > 1:
            uses = self._word_uses(state, index)
            word = select_best(-uses.astype(np.float64), noise[..., 0])
        first = np.minimum((noise[..., -1] * a).astype(np.int64), a - 1)
        return self._next_action(state, index, word, first)

    def update(
        self, state: TableState, index: Index, choice: IntArray, reinforcement: FloatArray
    ) -> None:
        a = self._values(state)
        unstarted = np.sum(state.tries[index], axis=-1) == 0
        super().update(state, index, choice, reinforcement)
        clock = np.sum(state.tries[index[:-1]], axis=(-2, -1)).astype(np.int64)
        success = reinforcement > 0
        visited = state.visited[index]
        visited = np.where(unstarted[..., None], False, visited)
        phase = np.where(unstarted, SEARCHING, state.phase[index])
        held = np.where(unstarted, choice, state.current[index])
        n = np.where(unstarted, 0, state.strikes[index])
        relearning = phase == RELEARNING
        recalled = relearning & (choice != self._scheduled(held, n, a))
        own_try = ~recalled
        # A success: hold the choice. A held choice's first failure: relearn from it.
        breaks = ~success & (phase == HOLDING)
        n = np.where(success, 0, np.where(breaks, 1, np.where(own_try, n + 1, n)))
        visited = np.where(breaks[..., None], False, visited)
        # A relearning that ran its whole schedule: search afresh from where it stands.
        exhausted = ~success & relearning & own_try & (n >= self._relearning_length())
        restart_at = self._scheduled(held, n, a)
        # A search steps its digit every `patience` failures; a pass over a word ends after
        # A of them (the radio's failures slipped the digits, or another cue's search shares
        # the word), and the leader then takes the word fewest other cues use, its own first.
        searching = ~success & (phase == SEARCHING)
        step = searching & (n % self.patience == 0)
        pass_over = step & (n % (self.patience * a) == 0)
        words = state.choices // a
        word = held // a
        if self.leads and words > 1 and np.any(pass_over):
            others_first = 2 * self._word_uses(state, index) + (np.arange(words) != word[..., None])
            word = np.where(pass_over, np.argmin(others_first, axis=-1), word)
            n = np.where(pass_over, 0, n)
        visited = np.where((pass_over | exhausted)[..., None], False, visited)
        state.visited[index] = visited
        stepped = self._next_action(state, index, word, held % a + 1)
        held = np.where(success, choice, held)
        held = np.where(step, stepped, np.where(exhausted, restart_at, held))
        n = np.where(exhausted, 0, n)
        phase = np.where(
            success, HOLDING, np.where(breaks, RELEARNING, np.where(exhausted, SEARCHING, phase))
        )
        # Marks: the choice a search holds is tried in this pass; a recalled pair is tried
        # in this relearning.
        mark = np.where(recalled, choice, held)
        state.visited[(*index, mark)] = np.where(
            success | breaks, state.visited[(*index, mark)], True
        )
        state.current[index] = held
        state.strikes[index] = n
        state.phase[index] = phase
        state.succeeded_at[index] = np.where(success, clock, state.succeeded_at[index])
        state.broken_at[index] = np.where(breaks, clock, state.broken_at[index])
