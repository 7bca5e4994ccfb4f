"""The in-process population engine: every arena's games of every round, the moves between
rounds, and the measures after each, in one process."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.population import PopulationBrain
from agents.randomness import DecisionSource
from schemas.population import GameRecord, PopulationSettings, PopulationSummary, RoundRecord
from schemas.settings import GameSettings
from world.arena_bodies import ArenaBodies
from world.population import (
    actions_of,
    convergence_round,
    cue_of_game,
    dialects,
    first_arenas,
    games_of_round,
    judged,
    moves_after_round,
    pair_success,
)


@dataclass
class Population:
    """The robots' brains and where each robot is."""

    settings: PopulationSettings
    brains: list[PopulationBrain]
    arena_of: list[int]

    @property
    def game(self) -> GameSettings:
        """The game of K robots (built once, with the brains)."""
        return self.brains[0].game

    @classmethod
    def build(cls, settings: PopulationSettings) -> Population:
        decisions = DecisionSource(settings.seed)
        game = settings.game
        brains = [PopulationBrain(game, decisions, index=i) for i in range(settings.robots)]
        return cls(settings, brains, first_arenas(settings.robots, settings.arenas))

    def members(self, arena: int) -> list[int]:
        return [robot for robot, here in enumerate(self.arena_of) if here == arena]


@dataclass
class PopulationResult:
    settings: PopulationSettings
    population: Population
    records: list[RoundRecord] = field(default_factory=list)
    #: Per round, per arena, where the robots it held stood when the round began (in robot
    #: order): what each arena's log line says (`world.arena_bodies`).
    stages: list[list[list[list[float]]]] = field(default_factory=list)
    wall_seconds: float = 0.0

    def summary(self) -> PopulationSummary:
        settings, records = self.settings, self.records
        games = sum(len(record.games) for record in records)
        last = records[-1]
        says = [brain.says() for brain in self.population.brains]
        spoken, _ = dialects(says, range(settings.robots))
        by_arena = [
            convergence_round([r.success_by_arena[a] for r in records])
            for a in range(settings.arenas)
        ]
        return PopulationSummary(
            settings=settings,
            rounds=len(records),
            games=games,
            game_iterations_per_second=games / self.wall_seconds if self.wall_seconds else 0.0,
            communicative_success=last.success,
            communicative_success_by_arena=last.success_by_arena,
            dialects=last.dialects,
            convergence_round=convergence_round([r.success for r in records]),
            convergence_round_by_arena=tuple(by_arena),
            lexicons=tuple(spoken.most_common()),
            outcome="completed",
        )


def play_round(
    population: Population,
    decisions: DecisionSource,
    round_: int,
    bodies: list[ArenaBodies] | None = None,
) -> RoundRecord:
    """One round of every arena; the arenas' bodies, if given, driven by what their robots
    did, and moved from arena to arena with them."""
    settings = population.settings
    game = population.game
    task = game.first_task
    brains = population.brains
    played = []
    for arena in range(settings.arenas):
        groups = games_of_round(decisions, round_, population.members(arena), settings.game_size)
        for index, group in enumerate(groups):
            speaker, *hearers = group
            cue = cue_of_game(decisions, round_, arena, index, game.n_cues)
            action, word, _ = brains[speaker].speak(round_, cue)
            said: dict[int, tuple[int, int | None]] = {speaker: (action, word)}
            for hearer in hearers:
                said[hearer] = (brains[hearer].hear(round_, word)[1], None)
            record = judged(task, arena, group, cue, said)
            for robot in group:
                brains[robot].learn_from(record, robot)
            played.append(record)
    moves = moves_after_round(
        decisions, round_, population.arena_of, settings.arenas, settings.migration
    )
    for robot, _, to in moves:
        population.arena_of[robot] = to
    done = actions_of(played)
    for arena_bodies in bodies or ():
        arena_bodies.played(round_, done, moves)
        arena_bodies.move()
    return measured(population, round_, tuple(played), tuple(moves))


def measured(
    population: Population,
    round_: int,
    games: tuple[GameRecord, ...],
    moves: tuple[tuple[int, int, int], ...],
) -> RoundRecord:
    """A round's record with the measures of the tables it left, robots where they now are."""
    settings = population.settings
    task = population.game.first_task
    says = [brain.says() for brain in population.brains]
    does = [brain.does() for brain in population.brains]
    everyone = range(settings.robots)
    arenas = [population.members(a) for a in range(settings.arenas)]
    spoken, unsettled = dialects(says, everyone)
    return RoundRecord(
        round=round_,
        games=games,
        migrations=moves,
        success=pair_success(task, says, does, everyone),
        success_by_arena=tuple(pair_success(task, says, does, m) for m in arenas),
        dialects=len(spoken),
        unsettled=unsettled,
        dialects_by_arena=tuple(len(dialects(says, m)[0]) for m in arenas),
    )


def arena_rounds(run_dir: Path, settings: PopulationSettings) -> list[list[dict[str, Any]]]:
    """Per round, each arena's log line (rounds every arena logged): from the logs arena 0
    gathered at the end (`rounds.jsonl`: the arenas may be on other hosts), or, before that,
    from every arena's own."""
    gathered = run_dir / "rounds.jsonl"
    if gathered.exists():
        lines = [json.loads(line) for line in gathered.read_text().splitlines()]
        logs = [[line for line in lines if line["arena"] == a] for a in range(settings.arenas)]
    else:
        logs = [
            [json.loads(line) for line in (run_dir / f"arena-{a}.jsonl").read_text().splitlines()]
            for a in range(settings.arenas)
        ]
    played = min(len(lines) for lines in logs)
    return [[lines[r] for lines in logs] for r in range(played)]


class Replay:
    """A population played elsewhere, taken up a round at a time (each arena's log line of
    the round) and measured by learning its games again: learning is a function of the
    choices made and the reinforcement, so the tables after each round are the players'."""

    def __init__(self, settings: PopulationSettings) -> None:
        self.population = Population.build(settings)
        self.result = PopulationResult(settings, self.population)

    def take(self, lines: list[dict[str, Any]]) -> RoundRecord:
        population = self.population
        lines = sorted(lines, key=lambda line: int(line["arena"]))
        games = tuple(
            GameRecord.model_validate(game, strict=False)
            for line in lines
            for game in line["games"]
        )
        for game in games:
            for robot in (game.speaker, *game.hearers):
                population.brains[robot].learn_from(game, robot)
        moves = sorted(
            (int(robot), int(here), int(to))
            for line in lines
            for robot, here, to in line["migrations"]
        )
        for robot, _, to in moves:
            population.arena_of[robot] = to
        record = measured(population, len(self.result.records) + 1, games, tuple(moves))
        self.result.records.append(record)
        self.result.stages.append([line.get("poses", []) for line in lines])
        return record


def replayed(settings: PopulationSettings, rounds: list[list[dict[str, Any]]]) -> PopulationResult:
    """The records of a population played elsewhere (per round, each arena's log line)."""
    replay = Replay(settings)
    for lines in rounds:
        replay.take(lines)
    return replay.result


def play_population(
    settings: PopulationSettings, *, on_round: Callable[[RoundRecord], None] | None = None
) -> PopulationResult:
    """Play every round of a population, rounds numbered from 1."""
    population = Population.build(settings)
    decisions = DecisionSource(settings.seed)
    result = PopulationResult(settings, population)
    bodies = [
        ArenaBodies(decisions, arena, population.members(arena), robots=settings.robots)
        for arena in range(settings.arenas)
    ]
    started = time.perf_counter()
    for round_ in range(1, settings.rounds + 1):
        result.stages.append([arena_bodies.stage() for arena_bodies in bodies])
        record = play_round(population, decisions, round_, bodies)
        result.records.append(record)
        if on_round is not None:
            on_round(record)
    result.wall_seconds = time.perf_counter() - started
    return result
