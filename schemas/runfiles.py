"""A run's folder: the name of every file in it, and a model of each file talkbots writes there
(the log's lines, the summary). The world, a resumed world, the launchers, `check`, `lexicon`,
the trace and the soak read and write a run only through these.

runs/<id>/settings.json      GameSettings          the game (the launcher writes it)
runs/<id>/log.jsonl          LogEntry per line     one line per iteration (the world)
runs/<id>/summary.json       RunSummary            the world's, completed by the launcher
runs/<id>/endpoint           one line              where another process joins the troupe
runs/<id>/checkpoints/       one .npz per robot    (agents/checkpoint.py)
runs/<id>/run.rrd            rerun recording       `--dashboard save`
runs/<id>/<process>.log      text                  each child's stdout and stderr
runs/<id>/ended-<who>.json   LauncherEnd           how a launcher's share of the run ended
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ValidationError
from pydantic_core import to_json

from schemas.base import CLOSED
from schemas.settings import GameSettings
from schemas.task import Task

log = logging.getLogger("talkbots.runfiles")


@dataclass(frozen=True)
class IterationRecord:
    """One iteration. heard: per follower, the word it decoded (None: nothing heard whole).
    A robot that did not act has -1 for its action (and the leader for its word)."""

    iteration: int
    cue: int
    leader_action: int
    word: int
    follower_actions: tuple[int, ...]
    reinforcement: int
    heard: tuple[int | None, ...] = ()

    def as_json(self) -> dict[str, Any]:
        return {
            "iteration": self.iteration,
            "cue": self.cue,
            "leader_action": self.leader_action,
            "word": self.word,
            "follower_actions": list(self.follower_actions),
            "heard": list(self.heard),
            "reinforcement": self.reinforcement,
        }


class FileModel(BaseModel):
    model_config = CLOSED


def entry_values(
    record: IterationRecord,
    *,
    missing: tuple[str, ...],
    at: float,
    poses: dict[str, tuple[float, float, float]],
    task_override: Task | None = None,
) -> dict[str, Any]:
    """A log line's fields by name, as LogEntry declares them: what `LogEntry.of` and
    `LogEntry.line_of` take."""
    return {
        **{f.name: getattr(record, f.name) for f in fields(record)},
        "missing": missing,
        "at": at,
        "poses": poses,
        "task_override": None if task_override is None else task_override.model_dump(mode="json"),
    }


class LogEntry(FileModel):
    """One line of log.jsonl: the iteration's record, who was missing, when it ended (epoch
    seconds), the bodies' poses (x m, y m, heading rad) when its turns were dealt (where the
    iteration before left them), and a task changed by control, on the first iteration it
    judged."""

    iteration: int
    cue: int
    leader_action: int
    word: int
    follower_actions: tuple[int, ...]
    heard: tuple[int | None, ...] = ()
    reinforcement: int
    missing: tuple[str, ...] = ()
    at: float | None = None
    poses: dict[str, tuple[float, float, float]] = {}
    #: Kept as written: an unreadable one is the audit's finding, not a reason to drop the line.
    task_override: dict[str, Any] | None = None

    @classmethod
    def of(cls, values: dict[str, Any]) -> LogEntry:
        """The entry of `entry_values(...)`."""
        # Built by the world every iteration from fields it just checked: no validation.
        return cls.model_construct(**values)

    def line(self) -> str:
        return self.model_dump_json(exclude_none=True)

    @classmethod
    def line_of(cls, values: dict[str, Any]) -> str:
        """`of(values).line()`, the same text, in one call of pydantic's serializer: the world
        writes a line every iteration, and building the model first made it five times as
        slow (21 against 7 us, warm)."""
        ordered = {name: values[name] for name in cls.model_fields if values[name] is not None}
        return to_json(ordered).decode()

    @property
    def record(self) -> IterationRecord:
        return IterationRecord(
            self.iteration,
            self.cue,
            self.leader_action,
            self.word,
            self.follower_actions,
            self.reinforcement,
            self.heard,
        )

    def changed_task(self) -> Task | None:
        """The task changed by control at this iteration; ValueError if it is unreadable."""
        if self.task_override is None:
            return None
        try:
            # From JSON, as written: strict models take arrays for tuples only there.
            return Task.model_validate_json(json.dumps(self.task_override))
        except ValidationError as error:
            raise ValueError(f"iteration {self.iteration}: unreadable task_override") from error


class ProcessExit(FileModel):
    name: str
    pid: int
    role: str
    robot_id: str | None
    exit_code: int | None
    log: str
    restarts: list[dict[str, int]] = []


class RunSummary(FileModel):
    """summary.json: what the world made of the run, and what its launcher adds (processes,
    start-up, failure, interruption). Fields a partial run does not know are None."""

    run: str | None = None
    settings: GameSettings
    outcome: str | None = None
    iterations_run: int | None = None
    convergence_iteration: int | None = None
    relearning_iterations: int | None = None
    iterations_per_second: float | None = None
    wall_seconds: float | None = None
    lexicon: dict[str, Any] | None = None
    #: robot -> {"successes": rows, "tries": rows}: every table of the robot, rows in order.
    tables: dict[str, dict[str, list[list[float]]]] = {}
    world_counters: dict[str, int] = {}
    paused_seconds: float = 0.0
    messages: dict[str, dict[str, dict[str, int]]] = {}
    robot_counters: dict[str, dict[str, int]] = {}
    #: {"links": [one object per sender -> receiver pair]}
    radio: dict[str, list[dict[str, Any]]] = {}
    troupe_ready_at: float | None = None
    iteration_latency_ms: dict[str, float] | None = None
    world_cpu_seconds: float | None = None
    processes: list[ProcessExit] = []
    startup_seconds: float | None = None
    failure: str | None = None
    interrupted: bool = False

    @property
    def radio_links(self) -> list[dict[str, Any]]:
        return self.radio.get("links", [])


class LauncherEnd(FileModel):
    """ended-<who>.json: how one launcher's share of the run ended."""

    launcher: str
    how: Literal["completed", "failed", "signal"]
    signal: str | None
    failure: str | None
    exit_code: int
    started_at: float
    ended_at: float
    processes: dict[str, int | None]


class _File:
    """A file of every run folder, by its name: `folder.log` is the folder's log.jsonl."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, folder: RunFolder, owner: type) -> Path:
        return folder.path / self.name


@dataclass(frozen=True)
class RunFolder:
    path: Path

    settings = _File("settings.json")
    log = _File("log.jsonl")
    summary = _File("summary.json")
    endpoint = _File("endpoint")
    checkpoints = _File("checkpoints")
    recording = _File("run.rrd")

    def process_log(self, name: str) -> Path:
        return self.path / f"{name}.log"

    def ended(self, who: str) -> Path:
        return self.path / f"ended-{who.replace(' ', '-')}.json"

    def write_settings(self, settings: GameSettings) -> Path:
        self.path.mkdir(parents=True, exist_ok=True)
        self.settings.write_text(settings.model_dump_json(indent=1) + "\n", encoding="utf-8")
        return self.settings

    def write_endpoint(self, endpoint: str) -> None:
        self.endpoint.write_text(endpoint + "\n", encoding="utf-8")

    def endpoint_port(self) -> int:
        return int(self.endpoint.read_text(encoding="utf-8").strip().rsplit(":", 1)[1])

    def read_log(self) -> list[LogEntry]:
        """Every line of the log; ValueError naming the file and line if one is unreadable."""
        if not self.log.exists():
            return []
        entries = []
        with self.log.open(encoding="utf-8") as lines:
            for number, line in enumerate(lines, start=1):
                if not line.strip():
                    continue
                try:
                    entries.append(LogEntry.model_validate_json(line))
                except ValidationError as error:
                    raise ValueError(f"{self.log}:{number}: not a log entry ({error})") from error
        return entries

    def take_up_log(self) -> list[LogEntry]:
        """The log's entries, for a world that takes the run up; a torn last line (the old
        world killed mid-write) is cut off the file, so the log stays one entry per line."""
        if not self.log.exists():
            return []
        entries: list[LogEntry] = []
        good_bytes = 0
        with self.log.open("rb") as lines:
            for line in lines:
                try:
                    entry = LogEntry.model_validate_json(line)
                except ValidationError:
                    log.warning("cutting a torn last line off %s", self.log)
                    break
                if entry.iteration != len(entries) + 1:
                    break
                entries.append(entry)
                good_bytes += len(line)
        with self.log.open("r+b") as file:
            file.truncate(good_bytes)
        return entries

    def read_summary(self) -> RunSummary:
        """ValueError naming the file if there is none or it is not a summary."""
        try:
            return RunSummary.model_validate_json(self.summary.read_bytes())
        except (OSError, ValidationError) as error:
            raise ValueError(f"{self.summary}: not a finished run's summary ({error})") from error

    def write_summary(self, summary: RunSummary) -> None:
        self.summary.write_text(summary.model_dump_json(indent=1) + "\n", encoding="utf-8")

    def write_end(self, end: LauncherEnd) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        self.ended(end.launcher).write_text(end.model_dump_json(indent=1) + "\n", encoding="utf-8")
