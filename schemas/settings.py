"""The settings of one game: the single model every engine, command and process is built from."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas.radio import RadioSettings

ScenarioName = Literal["paper", "bright-dark-warm", "context-words"]


@dataclass(frozen=True)
class ScenarioShape:
    """What a scenario fixes about the game: its cues, default words and actions, the contexts
    followers can tell apart, and the actions that solve each cue (for everyone)."""

    summary: str
    cues: int | None
    words: int | None
    actions: int | None
    contexts: int
    solution: tuple[int, ...] | None


SCENARIOS: dict[str, ScenarioShape] = {
    "paper": ScenarioShape(
        "the instructor's cues of the paper's section 3: cue k asks every robot for action k",
        None,
        None,
        None,
        1,
        None,
    ),
    "bright-dark-warm": ScenarioShape(
        "the world gives the cue (the zone the troupe stands in) and rewards reaching the next "
        "zone: from bright to dark, from dark to warm",
        2,
        2,
        6,
        1,
        (1, 4),
    ),
    "context-words": ScenarioShape(
        "4 behaviours, 2 words: followers must read the word by the light they stand in",
        4,
        2,
        4,
        2,
        None,
    ),
}

LearnerName = Literal["ie", "ie-stay", "ie-forget", "ucb1", "thompson", "sweep"]
LeaderMode = Literal["pair", "bound"]

#: The paper's two actions first; larger action sets continue with the world's other motions.
ACTION_NAMES = ("spin", "straight", "turn-left", "turn-right", "back-up", "stop")

#: The radio's framing sends a word as distinct 4-bit values: at most C(16, 8) words.
MAX_RADIO_WORDS = 12_870

#: Two float64 counters per table cell; refuse games whose tables could not fit in memory.
TABLE_MEMORY_LIMIT_BYTES = 2 * 1024**3


def robot_ids(robots: int) -> list[str]:
    """Robot ids by index: the leader first, then followers f1, f2, ..."""
    return ["leader", *(f"f{i}" for i in range(1, robots))]


def action_name(action: int) -> str:
    return ACTION_NAMES[action] if action < len(ACTION_NAMES) else f"action-{action}"


def word_name(word: int, words: int) -> str:
    """The paper's two words are high and low; bigger vocabularies are numbered."""
    if words == 2:
        return ("low", "high")[word]
    return f"w{word}"


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class LearnerSettings(StrictModel):
    name: LearnerName = "ie"
    z: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1.96
    formula: Literal["wilson", "printed"] = "wilson"
    forgetting: Annotated[float, Field(gt=0, le=1)] = 0.8
    exploration: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 2.0


class Task(StrictModel):
    """For each cue, the appropriate action of each robot (leader first): shape cues x robots.

    judge: "choice" rewards the actions the robots chose; "motion" the actions their bodies were
    seen to make in the world (a robot against a wall that chose straight did not go straight).
    """

    appropriate: tuple[tuple[int, ...], ...]
    judge: Literal["choice", "motion"] = "choice"

    @classmethod
    def uniform(cls, *, cues: int, robots: int) -> Task:
        """The default task: on cue k every robot does action k."""
        return cls(appropriate=tuple(tuple(k for _ in range(robots)) for k in range(cues)))


class GameSettings(StrictModel):
    robots: Annotated[int, Field(ge=2, le=1024)] = 2
    cues: Annotated[int, Field(ge=1, le=100_000)] | None = None
    words: Annotated[int, Field(ge=1, le=100_000)] | None = None
    actions: Annotated[int, Field(ge=1, le=100_000)] | None = None
    leader: LeaderMode = "pair"
    learner: LearnerSettings = LearnerSettings()
    task: Task | None = None
    task_change_at: Annotated[int, Field(ge=1)] | None = None
    new_task: Task | None = None
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    iterations: Annotated[int, Field(ge=1, le=10_000_000)] = 200
    radio: RadioSettings = RadioSettings()
    scenario: ScenarioName = "paper"
    #: Whether followers use the context their scenario offers (--no-context: they do not).
    context: bool = True
    #: Standard deviation of the Gaussian noise on light and heat readings (0: none).
    sensor_noise: Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)] = 0.0

    @model_validator(mode="after")
    def _fill_and_check(self) -> Self:
        shape = SCENARIOS[self.scenario]
        if shape.cues is not None and self.cues not in (None, shape.cues):
            raise ValueError(
                f"cues: scenario {self.scenario} has {shape.cues} cues, not {self.cues}"
            )
        cues = self.cues or shape.cues or self.words or 2
        words = self.words or shape.words or cues
        actions = self.actions or shape.actions or max(2, cues)
        if self.task is None and shape.solution is not None:
            if actions <= max(shape.solution):
                raise ValueError(
                    f"actions: scenario {self.scenario} needs {max(shape.solution) + 1}"
                )
            object.__setattr__(
                self,
                "task",
                Task(
                    appropriate=tuple(
                        tuple(action for _ in range(self.robots)) for action in shape.solution
                    )
                ),
            )
        object.__setattr__(self, "cues", cues)
        object.__setattr__(self, "words", words)
        object.__setattr__(self, "actions", actions)
        if self.task is None:
            if actions < cues:
                raise ValueError(
                    f"task: the default task needs one action per cue ({cues} cues, "
                    f"{actions} actions); give --task"
                )
            object.__setattr__(self, "task", Task.uniform(cues=cues, robots=self.robots))
        self._check_task("task", self.task)
        if (self.task_change_at is None) != (self.new_task is None):
            raise ValueError("task_change_at: give both --task-change-at and --new-task")
        if self.new_task is not None:
            self._check_task("new_task", self.new_task)
            assert self.task_change_at is not None
            if self.task_change_at >= self.iterations:
                raise ValueError(
                    f"task_change_at: {self.task_change_at} is not before the last iteration "
                    f"({self.iterations})"
                )
        if self.leader == "bound" and words < actions:
            raise ValueError(
                f"leader: bound mode ties each action to its own word, so it needs words >= "
                f"actions ({words} < {actions})"
            )
        if words > MAX_RADIO_WORDS:
            raise ValueError(
                f"words: the radio carries at most {MAX_RADIO_WORDS} words (distinct 4-bit "
                f"values per word), not {words}"
            )
        if self.table_bytes() > TABLE_MEMORY_LIMIT_BYTES:
            raise ValueError(
                f"words: the learner tables would need {self.table_bytes() / 1024**3:.1f} GiB "
                f"(limit {TABLE_MEMORY_LIMIT_BYTES / 1024**3:.0f} GiB)"
            )
        return self

    def _check_task(self, field: str, task: Task | None) -> None:
        assert task is not None
        rows = task.appropriate
        if len(rows) != self.cues:
            raise ValueError(f"{field}: has {len(rows)} cues, the game has {self.cues}")
        for cue, row in enumerate(rows):
            if len(row) != self.robots:
                raise ValueError(
                    f"{field}: cue {cue} lists {len(row)} robots, the game has {self.robots}"
                )
            for robot, action in enumerate(row):
                if not 0 <= action < self.n_actions:
                    raise ValueError(
                        f"{field}: cue {cue} names action {action} for robot {robot}, but "
                        f"robots have {self.n_actions} actions (0..{self.n_actions - 1})"
                    )

    # Filled in by the validator; these accessors give mypy plain ints.
    @property
    def n_cues(self) -> int:
        assert self.cues is not None
        return self.cues

    @property
    def n_words(self) -> int:
        assert self.words is not None
        return self.words

    @property
    def n_actions(self) -> int:
        assert self.actions is not None
        return self.actions

    @property
    def leader_choices(self) -> int:
        return self.n_actions * self.n_words if self.leader == "pair" else self.n_actions

    @property
    def contexts(self) -> int:
        """How many situations a follower tells apart by its own sensors (1: none)."""
        return SCENARIOS[self.scenario].contexts if self.context else 1

    @property
    def follower_rows(self) -> int:
        """Per context, one row per word and one for silence (no word heard whole)."""
        return self.contexts * (self.n_words + 1)

    @property
    def silence_row(self) -> int:
        return self.n_words

    def follower_row(self, heard: int | None, context: int = 0) -> int:
        return context * (self.n_words + 1) + (self.n_words if heard is None else heard)

    @property
    def first_task(self) -> Task:
        assert self.task is not None
        return self.task

    def table_cells(self) -> int:
        return (
            self.n_cues * self.leader_choices
            + (self.robots - 1) * self.follower_rows * self.n_actions
        )

    def table_bytes(self) -> int:
        return 2 * 8 * self.table_cells()

    def task_at(self, iteration: int) -> Task:
        """The task in force at an iteration (numbered from 1)."""
        changed = self.task_change_at is not None and iteration > self.task_change_at
        if changed and self.new_task is not None:
            return self.new_task
        return self.first_task


def load_task(path: Path, *, action_names: tuple[str, ...] = ACTION_NAMES) -> Task:
    """Read a task from TOML: `appropriate = [["spin", "straight"], ...]`, a row per cue.

    Entries are action names or indices. Raises ValueError naming the file and the problem.
    """
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise ValueError(f"task file {path}: cannot read it ({error.strerror})") from error
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"task file {path}: not valid TOML ({error})") from error
    unknown = set(document) - {"appropriate", "judge"}
    if unknown:
        raise ValueError(
            f"task file {path}: unknown key {sorted(unknown)[0]!r} (known: appropriate, judge)"
        )
    rows = document.get("appropriate")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, list) for r in rows):
        raise ValueError(f"task file {path}: 'appropriate' must be a list of rows, one per cue")
    resolved: list[tuple[int, ...]] = []
    for cue, row in enumerate(rows):
        actions: list[int] = []
        for entry in row:
            if isinstance(entry, bool) or not isinstance(entry, int | str):
                raise ValueError(f"task file {path}: cue {cue}: {entry!r} is not an action")
            if isinstance(entry, str):
                if entry not in action_names:
                    raise ValueError(
                        f"task file {path}: cue {cue}: unknown action {entry!r} "
                        f"(known: {', '.join(action_names)})"
                    )
                entry = action_names.index(entry)
            actions.append(entry)
        resolved.append(tuple(actions))
    judge = document.get("judge", "choice")
    if judge not in ("choice", "motion"):
        raise ValueError(f"task file {path}: judge must be 'choice' or 'motion', not {judge!r}")
    return Task(appropriate=tuple(resolved), judge=judge)
