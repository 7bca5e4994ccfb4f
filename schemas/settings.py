"""The settings of one game: the single model every engine, command and process is built from."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from schemas.flags import Flag
from schemas.learner_settings import LearnerSettings
from schemas.names import (
    LEADER_ID,
    MANNERS,
    MAX_VERBS,
    NAME_PATTERN,
    WORLD_ID,
    action_name,
    robot_ids,
    word_name,
)
from schemas.radio import RadioSettings, load_radio_config
from schemas.scenarios import SCENARIOS, ScenarioName
from schemas.task import StrictModel, Task, load_task

LeaderMode = Literal["pair", "bound"]


DEFAULT_VERBS = 3
DEFAULT_MODIFIERS = 2

#: The radio's framing sends a word as distinct 4-bit values: at most C(16, 8) words.
MAX_RADIO_WORDS = 12_870

#: Refuse games whose tables could not fit in memory.
TABLE_MEMORY_LIMIT_BYTES = 2 * 1024**3
#: A table cell holds two float64 counters and whether the enumerating learners tried it.
TABLE_BYTES_PER_CELL = 2 * 8 + 1


def task_file(path: Path) -> Task:
    return load_task(path)


TASK_FILE = {"dir_okay": False}
Count = Annotated[int, Field(ge=1, le=100_000)]


class GameSettings(StrictModel):
    robots: Annotated[
        int, Field(ge=2, le=1024), Flag(help="Troupe size: one leader and robots-1 followers.")
    ] = 2
    roster: Annotated[
        tuple[Annotated[str, Field(pattern=NAME_PATTERN)], ...],
        Flag(
            metavar="ID",
            help="The robots' ids, the leader's first, once per robot (default: leader, f1, "
            "f2, ...).",
        ),
    ] = ()
    cues: Annotated[Count | None, Flag(help="Number of cues K (default: words).")] = None
    words: Annotated[Count | None, Flag(help="Vocabulary size V (default: cues).")] = None
    actions: Annotated[Count | None, Flag(help="Actions per robot A (default: max(2, cues)).")] = (
        None
    )
    leader: Annotated[
        LeaderMode, Flag(help="pair: learn (action, word) per cue; bound: word tied to action.")
    ] = "pair"
    learner: LearnerSettings = LearnerSettings()
    task: Annotated[
        Task | None,
        Flag(
            metavar="FILE",
            load=task_file,
            path=TASK_FILE,
            help="Task TOML: appropriate = [[leader, follower...], ...] per cue.",
        ),
    ] = None
    task_change_at: Annotated[
        Annotated[int, Field(ge=1)] | None,
        Flag(help="Change to --new-task after this iteration."),
    ] = None
    new_task: Annotated[Task | None, Flag(metavar="FILE", load=task_file, path=TASK_FILE)] = None
    seed: Annotated[
        int, Field(ge=0, le=2**63 - 1), Flag(help="The seed of every random choice.")
    ] = 0
    iterations: Annotated[int, Field(ge=1, le=10_000_000), Flag(help="Iterations to play.")] = 200
    radio: Annotated[
        RadioSettings,
        Flag(
            "--radio-config",
            metavar="FILE",
            load=load_radio_config,
            path={"dir_okay": False},
            help='TOML: fault fields for every link, and [links."leader->f1"] overrides.',
        ),
    ] = RadioSettings()
    scenario: Annotated[ScenarioName, Flag(help="See `talkbots scenarios`.")] = "paper"
    #: Whether followers use the context their scenario offers (--no-context: they do not).
    context: Annotated[
        bool,
        Flag(switch_off="--no-context", help="Followers ignore the context their scenario offers."),
    ] = True
    #: Standard deviation of the Gaussian noise on light and heat readings (0: none).
    sensor_noise: Annotated[
        float,
        Field(ge=0.0, le=1.0, allow_inf_nan=False),
        Flag(help="Std of Gaussian noise on light and heat."),
    ] = 0.0
    #: The compositional scenario's verbs (motions) and modifiers (manners: speeds).
    verbs: Annotated[
        Annotated[int, Field(ge=1, le=MAX_VERBS)] | None,
        Flag(help=f"Compositional: motions (default {DEFAULT_VERBS})."),
    ] = None
    modifiers: Annotated[
        Annotated[int, Field(ge=1, le=len(MANNERS))] | None,
        Flag(help=f"Compositional: speeds (default {DEFAULT_MODIFIERS})."),
    ] = None
    #: Compositional: this many verb x modifier combinations are never cued while learning.
    held_out: Annotated[
        int,
        Field(ge=0, le=MAX_VERBS),
        Flag(help="Compositional: verb x modifier combinations never cued while learning."),
    ] = 0

    @property
    def robot_ids(self) -> list[str]:
        """The robots' ids by index: the roster's, or leader, f1, f2, ..."""
        return list(self.roster) if self.roster else robot_ids(self.robots)

    @property
    def leader_id(self) -> str:
        return self.roster[0] if self.roster else LEADER_ID

    @model_validator(mode="after")
    def _roster_fits(self) -> Self:
        if not self.roster:
            return self
        if len(self.roster) != self.robots:
            raise ValueError(f"roster: {len(self.roster)} ids for {self.robots} robots")
        if len(set(self.roster)) != len(self.roster) or WORLD_ID in self.roster:
            raise ValueError(f"roster: ids must be distinct and not {WORLD_ID!r}")
        return self

    @model_validator(mode="after")
    def _fill_and_check(self) -> Self:
        if self.scenario == "compositional":
            self._fill_composition()
        elif self.verbs is not None or self.modifiers is not None or self.held_out:
            raise ValueError(
                "verbs: --verbs, --modifiers and --held-out belong to --scenario compositional"
            )
        if self.learner.name == "compositional" and self.scenario != "compositional":
            raise ValueError("learner: the compositional learner needs --scenario compositional")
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
        self._check_change_and_limits(words=words, actions=actions)
        return self

    def _check_change_and_limits(self, *, words: int, actions: int) -> None:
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

    def _fill_composition(self) -> None:
        verbs = self.verbs or DEFAULT_VERBS
        modifiers = self.modifiers or DEFAULT_MODIFIERS
        combinations = verbs * modifiers
        for name in ("cues", "words", "actions"):
            given = getattr(self, name)
            if given not in (None, combinations):
                raise ValueError(
                    f"{name}: the compositional scenario has verbs x modifiers = "
                    f"{verbs} x {modifiers} = {combinations} {name}, not {given}"
                )
            object.__setattr__(self, name, combinations)
        object.__setattr__(self, "verbs", verbs)
        object.__setattr__(self, "modifiers", modifiers)
        if self.held_out and (verbs < 2 or modifiers < 2 or self.held_out > verbs):
            raise ValueError(
                f"held_out: at most one combination per verb can be held out, with at least 2 "
                f"verbs and 2 modifiers ({self.held_out} of {verbs} x {modifiers})"
            )
        for task in (self.task, self.new_task):
            if task is not None and task.judge != "choice":
                raise ValueError(
                    "task: the compositional scenario judges choices (a motion judge cannot "
                    "tell the speeds apart)"
                )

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
    def robots_read_sensors(self) -> bool:
        """Whether any robot's decisions use its sensor readings: only then do the turns carry
        them (a follower that tells contexts apart by the light it stands in)."""
        return self.contexts > 1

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

    # -- the compositional scenario ---------------------------------------------------------
    @property
    def composition(self) -> tuple[int, int] | None:
        """(verbs, modifiers) in the compositional scenario. Cues, actions and utterances are
        all numbered verb * modifiers + modifier."""
        if self.scenario != "compositional":
            return None
        assert self.verbs is not None and self.modifiers is not None
        return self.verbs, self.modifiers

    @property
    def compositional(self) -> bool:
        """Whether the robots learn each word once (else one table row per whole utterance)."""
        return self.learner.name == "compositional"

    @property
    def radio_vocabularies(self) -> tuple[int, ...]:
        """The vocabulary of each word of an utterance, in the order they are said."""
        return self.composition or (self.n_words,)

    def utterance_words(self, word: int) -> tuple[int, ...]:
        """An utterance's words: (verb word, modifier word), or the single word."""
        composition = self.composition
        return divmod(word, composition[1]) if composition else (word,)

    def utterance(self, words: tuple[int | None, ...]) -> int | None:
        """The utterance index of the words heard; None unless every word was heard."""
        if any(w is None for w in words):
            return None
        composition = self.composition
        if composition is None:
            return words[0]
        verb, modifier = words
        assert verb is not None and modifier is not None
        return verb * composition[1] + modifier

    @property
    def held_out_cues(self) -> tuple[int, ...]:
        """Verb v's combination with modifier v+1 (mod modifiers), for the first held_out
        verbs: every verb and every modifier is still cued in some other combination."""
        composition = self.composition
        if composition is None:
            return ()
        modifiers = composition[1]
        return tuple(v * modifiers + (v + 1) % modifiers for v in range(self.held_out))

    @property
    def training_cues(self) -> tuple[int, ...]:
        held = set(self.held_out_cues)
        return tuple(c for c in range(self.n_cues) if c not in held)

    def action_label(self, action: int) -> str:
        composition = self.composition
        if composition is None:
            return action_name(action)
        motion, manner = divmod(action, composition[1])
        return f"{action_name(motion)} {MANNERS[manner][0]}"

    def word_label(self, word: int) -> str:
        if self.composition is None:
            return word_name(word, self.n_words)
        verb, modifier = self.utterance_words(word)
        return f"v{verb} m{modifier}"

    # -- memory ------------------------------------------------------------------------------
    def table_cells_by_robot(self) -> dict[str, int]:
        """Learner table cells (each two float64 counters) per robot."""
        composition = self.composition
        if self.compositional and composition is not None:
            verbs, modifiers = composition
            pair = self.leader == "pair"
            leader = verbs**2 * (verbs if pair else 1) + modifiers**2 * (modifiers if pair else 1)
            follower = (verbs + 1) * verbs + (modifiers + 1) * modifiers
        else:
            leader = self.n_cues * self.leader_choices
            follower = self.follower_rows * self.n_actions
        ids = self.robot_ids
        return {ids[0]: leader, **dict.fromkeys(ids[1:], follower)}

    def table_cells(self) -> int:
        return sum(self.table_cells_by_robot().values())

    def table_bytes(self) -> int:
        return TABLE_BYTES_PER_CELL * self.table_cells()

    def task_at(self, iteration: int) -> Task:
        """The task in force at an iteration (numbered from 1)."""
        changed = self.task_change_at is not None and iteration > self.task_change_at
        if changed and self.new_task is not None:
            return self.new_task
        return self.first_task
