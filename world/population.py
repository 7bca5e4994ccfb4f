"""A population's rules and measures, shared by every engine that plays one.

Each round, every arena splits the robots it holds into games of K (in an order drawn anew each
round; the first of each game speaks, the rest hear, the K-1 left over sit out), draws each
game's cue, and plays them; then each robot moves to another arena with probability P. Every
draw is counter-based: the same seed gives the same population, in any engine.

Communicative success, all pairs: for every ordered pair (speaker s, hearer h) of distinct
robots and every cue c, s's learned (action, word) for c and h's learned action for that word,
both appropriate (the task's speaker position and its first hearer position); the fraction of
such (s, h, c) that succeed, over the whole population or the robots of one arena.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

from pydantic_core import to_json

from agents.population import ARENA_BASE, robot_coordinate
from agents.randomness import DecisionSource, Purpose
from schemas.population import GameRecord
from schemas.task import Task
from world.task import task_reinforcement

#: A robot's learned language: per cue, (action, word) or None; per word, an action or None.
Says = Sequence[tuple[int, int] | None]
Does = Sequence[int | None]


def first_arenas(robots: int, arenas: int) -> list[int]:
    """Where each robot starts: dealt round the arenas, so each holds N/A give or take one."""
    return [index % arenas for index in range(robots)]


def games_of_round(
    decisions: DecisionSource, round_: int, members: Sequence[int], game_size: int
) -> list[tuple[int, ...]]:
    """An arena's games in a round: its robots (indices) in an order drawn for the round, cut
    into groups of game_size; the first of a group speaks."""
    keys = {
        robot: decisions.uniform(robot_coordinate(robot), round_, Purpose.PAIRING)
        for robot in members
    }
    order = sorted(members, key=lambda robot: (keys[robot], robot))
    games = len(order) // game_size
    return [tuple(order[g * game_size : (g + 1) * game_size]) for g in range(games)]


def cue_of_game(decisions: DecisionSource, round_: int, arena: int, game: int, cues: int) -> int:
    draw = decisions.uniform(ARENA_BASE + arena, round_, Purpose.CUE, game)
    return min(int(draw * cues), cues - 1)


def moves_after_round(
    decisions: DecisionSource, round_: int, arena_of: Sequence[int], arenas: int, chance: float
) -> list[tuple[int, int, int]]:
    """(robot, from, to) for each robot that migrates after a round: with probability `chance`,
    to one of the other arenas, each as likely."""
    moves = []
    for robot, here in enumerate(arena_of):
        moves += moves_from(decisions, round_, [robot], here, arenas, chance)
    return moves


def moves_from(
    decisions: DecisionSource,
    round_: int,
    robots: Sequence[int],
    here: int,
    arenas: int,
    chance: float,
) -> list[tuple[int, int, int]]:
    """The moves of the robots of one arena (what an arena decides for its own robots)."""
    if arenas < 2 or chance <= 0.0:
        return []
    moves = []
    for robot in robots:
        coordinate = robot_coordinate(robot)
        if decisions.uniform(coordinate, round_, Purpose.MIGRATION, 0) >= chance:
            continue
        pick = decisions.uniform(coordinate, round_, Purpose.MIGRATION, 1)
        other = min(int(pick * (arenas - 1)), arenas - 2)
        moves.append((robot, here, other if other < here else other + 1))
    return moves


def judged(
    task: Task,
    arena: int,
    game: tuple[int, ...],
    cue: int,
    said: dict[int, tuple[int, int | None]],
) -> GameRecord:
    """A game's record from what its players did (robot -> (action, word)), a missing one
    acting wrongly: the reinforcement the task says."""
    speaker, *hearers = game
    action, word = said.get(speaker, (None, None))
    done = [said[h][0] if h in said else None for h in hearers]
    return GameRecord(
        arena=arena,
        speaker=speaker,
        hearers=tuple(hearers),
        cue=cue,
        action=-1 if action is None else action,
        word=-1 if word is None else word,
        hearer_actions=tuple(-1 if a is None else a for a in done),
        reinforcement=task_reinforcement(task, cue, [action, *done]),
    )


def pair_success(
    task: Task, says: Sequence[Says], does: Sequence[Does], robots: Sequence[int]
) -> float:
    """All-pairs communicative success among `robots` (1.0 for fewer than two)."""
    if len(robots) < 2:
        return 1.0
    cues = len(task.appropriate)
    hits = 0
    for cue in range(cues):
        speaker_wants, hearer_wants = task.appropriate[cue][0], task.appropriate[cue][1]
        # How many of the robots do the right thing for each word: a speaker's success is the
        # count for its word, less itself.
        right_for_word: Counter[int] = Counter()
        for robot in robots:
            for word, action in enumerate(does[robot]):
                if action == hearer_wants:
                    right_for_word[word] += 1
        for speaker in robots:
            said = says[speaker][cue]
            if said is None or said[0] != speaker_wants:
                continue
            word = said[1]
            hits += right_for_word[word] - (does[speaker][word] == hearer_wants)
    pairs = len(robots) * (len(robots) - 1)
    return hits / (pairs * cues)


def lexicon_of(says: Says) -> tuple[int, ...] | None:
    """A robot's cue -> word map, None until it has learned a word for every cue."""
    words = [None if said is None else said[1] for said in says]
    return None if None in words else tuple(w for w in words if w is not None)


def dialects(says: Sequence[Says], robots: Sequence[int]) -> tuple[Counter[tuple[int, ...]], int]:
    """The complete cue -> word maps spoken among `robots`, each with its speakers, and how
    many robots have no complete map yet."""
    spoken: Counter[tuple[int, ...]] = Counter()
    unsettled = 0
    for robot in robots:
        lexicon = lexicon_of(says[robot])
        if lexicon is None:
            unsettled += 1
        else:
            spoken[lexicon] += 1
    return spoken, unsettled


def convergence_round(successes: Sequence[float]) -> int | None:
    """The first round (numbered from 1) from which success stays 1; None if the last is not."""
    first = None
    for round_, success in enumerate(successes, start=1):
        first = (first or round_) if success >= 1.0 else None
    return first


def round_line(
    round_: int,
    arena: int,
    held: Sequence[int],
    games: Sequence[GameRecord],
    moves: Sequence[tuple[int, int, int]],
    poses: Sequence[Sequence[float]],
) -> str:
    """An arena's log line of a round (what it sends a dashboard too): where the robots it
    held stood when the round's turns were dealt (`poses`, in the order of `members`), the
    games, the moves after it. pydantic's serializer writes it in one call: json.dumps of the
    games' dumps took four times as long."""
    line = {
        "round": round_,
        "arena": arena,
        "members": list(held),
        "poses": list(poses),
        "games": list(games),
        "migrations": [list(move) for move in moves],
    }
    return to_json(line).decode()


def actions_of(games: Iterable[GameRecord]) -> dict[int, int]:
    """What each player of these games did (a robot that did not act is left out)."""
    done = {}
    for game in games:
        for robot, action in zip(
            (game.speaker, *game.hearers), (game.action, *game.hearer_actions), strict=True
        ):
            if action >= 0:
                done[robot] = action
    return done


def games_played(
    history: list[tuple[int, list[GameRecord]]], robot: int, *, after: int, before: int
) -> tuple[tuple[int, GameRecord], ...]:
    """The (round, game) of every game `robot` played in a round between after and before
    (both left out), from an arena's history: what a restarted robot learns again."""
    return tuple(
        (round_, game)
        for round_, played in history
        if after < round_ < before
        for game in played
        if robot in (game.speaker, *game.hearers)
    )
