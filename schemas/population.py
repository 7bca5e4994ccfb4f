"""A population's settings and records: N robots in A arenas playing games of K robots, round
after round, migrating between arenas (the naming game's setting, with the troupe's tasks and
learners)."""

from __future__ import annotations

from typing import Annotated, Self

from pydantic import Field, model_validator

from schemas.flags import Flag
from schemas.learner_settings import LearnerSettings
from schemas.settings import TASK_FILE, Count, GameSettings, task_file
from schemas.task import StrictModel, Task

#: Robot ids of a population: r0, r1, ...
ROBOT_PREFIX = "r"


class PopulationSettings(StrictModel):
    robots: Annotated[int, Field(ge=2, le=4096), Flag(help="Population size N.")] = 8
    arenas: Annotated[int, Field(ge=1, le=256), Flag(help="Arenas A (world processes).")] = 1
    game_size: Annotated[
        int, Field(ge=2, le=64), Flag(help="Robots per game K: one speaker, K-1 hearers.")
    ] = 2
    migration: Annotated[
        float,
        Field(ge=0.0, le=1.0, allow_inf_nan=False),
        Flag(help="Chance P that a robot moves to another arena between rounds."),
    ] = 0.0
    rounds: Annotated[int, Field(ge=1, le=10_000_000), Flag(help="Rounds to play.")] = 200
    seed: Annotated[
        int, Field(ge=0, le=2**63 - 1), Flag(help="The seed of every random choice.")
    ] = 0
    cues: Annotated[Count | None, Flag(help="Number of cues (default: words).")] = None
    words: Annotated[Count | None, Flag(help="Vocabulary size (default: cues).")] = None
    actions: Annotated[Count | None, Flag(help="Actions per robot (default: max(2, cues)).")] = None
    learner: LearnerSettings = LearnerSettings()
    task: Annotated[
        Task | None,
        Flag(
            metavar="FILE",
            load=task_file,
            path=TASK_FILE,
            help="Task TOML: appropriate = [[speaker, hearer...], ...] per cue, K robots each.",
        ),
    ] = None

    @model_validator(mode="after")
    def _fits(self) -> Self:
        if self.game_size > self.robots:
            raise ValueError(
                f"game_size: a game of {self.game_size} robots needs at least that many, "
                f"the population has {self.robots}"
            )
        if self.arenas > self.robots:
            raise ValueError(
                f"arenas: {self.arenas} arenas for {self.robots} robots leaves one empty"
            )
        self.game  # noqa: B018 (builds and so checks the game of K robots: the task's width)
        return self

    @property
    def game(self) -> GameSettings:
        """The game each group of K plays: the speaker in the leader's place, the hearers in
        the followers'. A task that does not list K robots per cue is refused here."""
        return GameSettings(
            robots=self.game_size,
            cues=self.cues,
            words=self.words,
            actions=self.actions,
            learner=self.learner,
            task=self.task,
            seed=self.seed,
            iterations=self.rounds,
        )

    @property
    def robot_ids(self) -> list[str]:
        return [f"{ROBOT_PREFIX}{i}" for i in range(self.robots)]


class GameRecord(StrictModel):
    """One game of a round: who played, what was cued, said and done, and the reinforcement."""

    arena: int
    speaker: int
    hearers: tuple[int, ...]
    cue: int
    action: int
    word: int
    hearer_actions: tuple[int, ...]
    reinforcement: int


class RoundRecord(StrictModel):
    """One round: its games, the moves after it, and the measures of the tables it left."""

    round: int
    games: tuple[GameRecord, ...]
    #: (robot, from arena, to arena), after the round's games.
    migrations: tuple[tuple[int, int, int], ...]
    #: All-pairs communicative success (see world/population.py), overall and per arena.
    success: float
    success_by_arena: tuple[float, ...]
    #: Classes of robots speaking the same complete cue -> word map, and robots whose map is
    #: not complete yet.
    dialects: int
    unsettled: int
    dialects_by_arena: tuple[int, ...]

    def as_json(self) -> str:
        return self.model_dump_json()


class PopulationSummary(StrictModel):
    settings: PopulationSettings
    rounds: int
    games: int
    game_iterations_per_second: float
    communicative_success: float
    communicative_success_by_arena: tuple[float, ...]
    dialects: int
    #: The round from which all-pairs success stays 1 (None: never), overall and per arena.
    convergence_round: int | None
    convergence_round_by_arena: tuple[int | None, ...]
    #: Each dialect's cue -> word map and how many robots speak it, the most spoken first.
    lexicons: tuple[tuple[tuple[int, ...], int], ...]
    outcome: str
    #: A distributed run's processes: name, pid, role, robot or arena id, exit code.
    processes: tuple[dict[str, str | int | None], ...] = ()
