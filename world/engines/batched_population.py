"""The batched population engine: many seeds of one population at once, seeds x robots as
arrays. Per seed it makes the in-process engine's choices (world/engines/population.py): the
same draws, the same order of play, the same rules over arrays. Tested against it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from agents.brains import rule_for_robot
from agents.learners import Rule, TableState
from agents.population import ARENA_BASE, POPULATION_ROBOT_BASE
from agents.randomness import BatchedDecisionSource, Purpose
from schemas.population import PopulationSettings
from world.population import first_arenas

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


def learned_choices(state: TableState) -> IntArray:
    """agents.brains.learned_choice for every row of every table: -1 where nothing in the row
    has succeeded."""
    successes, tries = state.successes, state.tries
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(tries > 0, successes / tries, -1.0)
    best = rate >= rate.max(axis=-1, keepdims=True) - 1e-12
    chosen = np.argmax(np.where(best, successes, -np.inf), axis=-1)
    return np.where(np.any(successes > 0, axis=-1), chosen, -1)


@dataclass
class RoundArrays:
    """A round of every seed, per robot (seeds, robots): the action it took and the word it
    said (-1: sat out, did not speak), its reinforcement (-1: sat out), its arena after."""

    action: IntArray
    word: IntArray
    reinforcement: IntArray
    arena: IntArray
    success: FloatArray
    success_by_arena: FloatArray


@dataclass
class BatchedPopulationResult:
    seeds: IntArray
    #: (rounds, seeds): all-pairs success over the population after each round.
    success: FloatArray
    #: (rounds, seeds, arenas): the same within each arena.
    success_by_arena: FloatArray
    #: Per seed: dialects and robots without a complete map, after the last round.
    dialects: IntArray
    unsettled: IntArray
    games: int
    #: Per seed, after the last round: classes of mutually intelligible robots.
    languages: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    recorded: list[RoundArrays] = field(default_factory=list)
    #: With migrants: rounds each migrant took to be understood, and those censored.
    migrant_rounds: list[int] = field(default_factory=list)
    migrants_censored: int = 0


class _Tables:
    """One kind of table (speaker or hearer) of every robot of every seed: (seeds*robots, rows,
    choices), robot r of seed s at s * robots + r."""

    def __init__(self, rule: Rule, batch: int, *, rows: int, choices: int) -> None:
        self.rule = rule
        self.state = TableState.zeros(batch, rows=rows, choices=choices)
        self.width = rule.noise_width(choices)
        self.slots = np.arange(self.width, dtype=np.int64)


def _pair_success(
    appropriate: IntArray,
    said_action: IntArray,
    said_word: IntArray,
    does: IntArray,
    member: npt.NDArray[np.bool_],
) -> FloatArray:
    """world.population.pair_success per seed, among the robots where `member` (seeds,
    robots): said_* (seeds, robots, cues), does (seeds, robots, words)."""
    seeds, _, cues = said_action.shape
    count = member.sum(axis=1)
    hits = np.zeros(seeds)
    rows = np.arange(seeds)[:, None]
    for cue in range(cues):
        speaker_wants, hearer_wants = appropriate[cue, 0], appropriate[cue, 1]
        right = (does == hearer_wants) & member[:, :, None]
        right_for_word = right.sum(axis=1)
        word = np.maximum(said_word[:, :, cue], 0)
        speaks = member & (said_action[:, :, cue] == speaker_wants)
        itself = np.take_along_axis(right, word[:, :, None], axis=2)[:, :, 0]
        gained = right_for_word[rows, word] - itself
        hits += np.where(speaks, gained, 0).sum(axis=1)
    pairs = count * (count - 1) * cues
    return np.where(count < 2, 1.0, hits / np.maximum(pairs, 1))


def _dialects(said_word: IntArray) -> tuple[IntArray, IntArray]:
    """Per seed: distinct complete cue -> word maps, and robots without one."""
    complete = np.all(said_word >= 0, axis=2)
    base = int(said_word.max(initial=0)) + 1
    code = np.zeros(said_word.shape[:2], dtype=np.int64)
    for cue in range(said_word.shape[2]):
        code = code * base + np.maximum(said_word[:, :, cue], 0)
    code = np.sort(np.where(complete, code, -1), axis=1)
    fresh = code >= 0
    fresh[:, 1:] &= code[:, 1:] != code[:, :-1]
    return fresh.sum(axis=1), (~complete).sum(axis=1)


def _understood(
    appropriate: IntArray, said_action: IntArray, said_word: IntArray, does: IntArray
) -> npt.NDArray[np.bool_]:
    """(seeds, speakers, hearers): whether the hearer understands the speaker on every cue."""
    seeds, robots, cues = said_action.shape
    understood = np.ones((seeds, robots, robots), dtype=bool)
    for cue in range(cues):
        speaks = said_action[:, :, cue] == appropriate[cue, 0]
        right = np.swapaxes(does == appropriate[cue, 1], 1, 2)  # (seeds, words, hearers)
        word = np.maximum(said_word[:, :, cue], 0)
        understood &= speaks[:, :, None] & np.take_along_axis(right, word[:, :, None], axis=1)
    return understood


class _Migrants:
    """Rounds from a robot's arrival in an arena until every robot there understands it (a
    migrant that leaves first, or is not understood by the end, is censored)."""

    def __init__(self, n_seeds: int, robots: int) -> None:
        self.arrived = np.full((n_seeds, robots), -1, dtype=np.int64)
        self.rounds: list[int] = []
        self.censored = 0

    def after(
        self,
        round_: int,
        before: IntArray,
        arena_of: IntArray,
        understood: npt.NDArray[np.bool_],
        *,
        timed: bool,
    ) -> None:
        moved = arena_of != before
        self.arrived[moved & ~timed] = -1
        moved &= timed
        self.censored += int(np.sum(moved & (self.arrived >= 0)))
        self.arrived[moved] = round_
        together = arena_of[:, :, None] == arena_of[:, None, :]
        by_all = np.all(understood | ~together, axis=2)
        done = (self.arrived >= 0) & by_all
        self.rounds += (round_ - self.arrived[done]).tolist()
        self.arrived[done] = -1

    def finish(self) -> None:
        self.censored += int(np.sum(self.arrived >= 0))


def _languages(
    appropriate: IntArray, said_action: IntArray, said_word: IntArray, does: IntArray
) -> IntArray:
    """Per seed, the classes of mutually intelligible robots: r and r' are in one when each
    understands the other on every cue, and classes join through shared members (synonyms
    keep robots of one language apart in the dialect count, not in this one)."""
    robots = said_action.shape[1]
    understood = _understood(appropriate, said_action, said_word, does)
    joined = (understood & np.swapaxes(understood, 1, 2)) | np.eye(robots, dtype=bool)
    for _ in range(max(1, int(np.ceil(np.log2(robots))))):
        joined = np.matmul(joined.astype(np.int32), joined.astype(np.int32)) > 0
    first = np.argmax(joined, axis=2)
    classes: IntArray = (first == np.arange(robots)).sum(axis=1)
    return classes


def play_population_batched(
    settings: PopulationSettings,
    seeds: IntArray,
    *,
    record: bool = False,
    migrants_from: int | None = None,
) -> BatchedPopulationResult:
    """Play `settings` once per seed (settings.seed is ignored); `migrants_from`: time how
    long each robot arriving in an arena from this round on takes to be understood there."""
    seeds = np.asarray(seeds, dtype=np.int64)
    game = settings.game
    n_seeds, robots, size, arenas = len(seeds), settings.robots, settings.game_size, settings.arenas
    actions_n = game.n_actions
    appropriate = np.array(game.first_task.appropriate, dtype=np.int64)
    decisions = BatchedDecisionSource(seeds)
    speakers = _Tables(
        rule_for_robot(game, 0), n_seeds * robots, rows=game.n_cues, choices=game.leader_choices
    )
    hearers = _Tables(
        rule_for_robot(game, 1), n_seeds * robots, rows=game.follower_rows, choices=actions_n
    )
    arena_of = np.tile(np.array(first_arenas(robots, arenas), dtype=np.int64), (n_seeds, 1))
    coordinates = POPULATION_ROBOT_BASE + np.arange(robots, dtype=np.int64)
    seed_rows = np.arange(n_seeds)[:, None]
    positions = np.arange(robots)[None, :]
    arena_ids = np.arange(arenas)
    zero = np.zeros(1, dtype=np.int64)
    success = np.zeros((settings.rounds, n_seeds))
    success_by_arena = np.zeros((settings.rounds, n_seeds, arenas))
    result = BatchedPopulationResult(seeds, success, success_by_arena, zero, zero, 0)
    arrivals = _Migrants(n_seeds, robots)

    for round_ in range(1, settings.rounds + 1):
        pairing = decisions.uniform_grid(
            seed_rows, coordinates[None, :], round_, Purpose.PAIRING, zero
        )
        order = np.lexsort((pairing, arena_of), axis=-1)
        in_order = np.take_along_axis(arena_of, order, axis=1)
        counts = (arena_of[:, :, None] == arena_ids).sum(axis=1)
        starts = np.cumsum(counts, axis=1) - counts
        rank = positions - np.take_along_axis(starts, in_order, axis=1)
        playing = rank // size < np.take_along_axis(counts // size, in_order, axis=1)
        seed, at = np.nonzero(playing & (rank % size == 0))
        game_index = rank[seed, at] // size
        cue_draw = decisions.uniform_grid(
            seed, ARENA_BASE + in_order[seed, at], round_, Purpose.CUE, game_index
        )
        cue = np.minimum((cue_draw * game.n_cues).astype(np.int64), game.n_cues - 1)
        speaker = order[seed, at]
        choice = _choose(speakers, decisions, round_, seed, speaker, cue, robots)
        action, word = choice % actions_n, choice // actions_n
        correct = action == appropriate[cue, 0]
        heard = []
        for position in range(1, size):
            hearer = order[seed, at + position]
            done = _choose(hearers, decisions, round_, seed, hearer, word, robots)
            correct &= done == appropriate[cue, position]
            heard.append((hearer, done))
        reward = correct.astype(np.float64)
        speakers.rule.update(speakers.state, (seed * robots + speaker, cue), choice, reward)
        for hearer, done in heard:
            hearers.rule.update(hearers.state, (seed * robots + hearer, word), done, reward)
        result.games += len(seed)

        before = arena_of
        if arenas > 1 and settings.migration > 0.0:
            moving = (
                decisions.uniform_grid(
                    seed_rows, coordinates[None, :], round_, Purpose.MIGRATION, zero
                )
                < settings.migration
            )
            pick = decisions.uniform_grid(
                seed_rows, coordinates[None, :], round_, Purpose.MIGRATION, zero + 1
            )
            other = np.minimum((pick * (arenas - 1)).astype(np.int64), arenas - 2)
            arena_of = np.where(moving, other + (other >= arena_of), arena_of)

        said_action, said_word, does = _learned(
            speakers, hearers, n_seeds, robots, game.n_words, actions_n
        )
        success[round_ - 1] = _pair_success(
            appropriate, said_action, said_word, does, arena_of >= 0
        )
        for arena in range(arenas):
            success_by_arena[round_ - 1, :, arena] = _pair_success(
                appropriate, said_action, said_word, does, arena_of == arena
            )
        if migrants_from is not None:
            understood = _understood(appropriate, said_action, said_word, does)
            arrivals.after(round_, before, arena_of, understood, timed=round_ >= migrants_from)
        if record:
            result.recorded.append(
                _round_arrays(
                    n_seeds,
                    robots,
                    seed,
                    speaker,
                    action,
                    word,
                    heard,
                    correct,
                    arena_of,
                    success[round_ - 1],
                    success_by_arena[round_ - 1],
                )
            )
    said_action, said_word, does = _learned(
        speakers, hearers, n_seeds, robots, game.n_words, actions_n
    )
    result.dialects, result.unsettled = _dialects(said_word)
    result.languages = _languages(appropriate, said_action, said_word, does)
    arrivals.finish()
    result.migrant_rounds, result.migrants_censored = arrivals.rounds, arrivals.censored
    return result


def _choose(
    tables: _Tables,
    decisions: BatchedDecisionSource,
    round_: int,
    seed: npt.NDArray[np.intp],
    robot: IntArray,
    row: IntArray,
    robots: int,
) -> IntArray:
    noise = decisions.uniform_grid(
        seed[:, None],
        POPULATION_ROBOT_BASE + robot[:, None],
        round_,
        Purpose.CHOICE,
        tables.slots[None, :],
    )
    return tables.rule.choose(tables.state, (seed * robots + robot, row), noise)


def _learned(
    speakers: _Tables, hearers: _Tables, n_seeds: int, robots: int, words: int, actions: int
) -> tuple[IntArray, IntArray, IntArray]:
    """Every robot's learned (action, word) per cue and action per word, -1 for none:
    (seeds, robots, cues) twice and (seeds, robots, words)."""
    said = learned_choices(speakers.state).reshape(n_seeds, robots, -1)
    does = learned_choices(hearers.state).reshape(n_seeds, robots, -1)[:, :, :words]
    return (
        np.where(said >= 0, said % actions, -1),
        np.where(said >= 0, said // actions, -1),
        does,
    )


def _round_arrays(
    n_seeds: int,
    robots: int,
    seed: npt.NDArray[np.intp],
    speaker: IntArray,
    action: IntArray,
    word: IntArray,
    heard: list[tuple[IntArray, IntArray]],
    correct: npt.NDArray[np.bool_],
    arena_of: IntArray,
    success: FloatArray,
    success_by_arena: FloatArray,
) -> RoundArrays:
    took = np.full((n_seeds, robots), -1, dtype=np.int64)
    said = np.full_like(took, -1)
    reinforced = np.full_like(took, -1)
    took[seed, speaker], said[seed, speaker] = action, word
    reinforced[seed, speaker] = correct
    for hearer, done in heard:
        took[seed, hearer] = done
        reinforced[seed, hearer] = correct
    return RoundArrays(
        took, said, reinforced, arena_of.copy(), success.copy(), success_by_arena.copy()
    )
