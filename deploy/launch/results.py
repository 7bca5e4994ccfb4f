"""What a launcher makes of a finished run: its records, its summary completed with the
processes' exits, the --json document."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from deploy.launch.local import TroupeRun, start_troupe, supervise
from deploy.launch.supervisor import Supervisor
from schemas.processes import TroupeOptions
from schemas.runfiles import IterationRecord, ProcessExit, RunFolder, RunSummary
from schemas.settings import GameSettings


def read_records(run_dir: Path) -> list[IterationRecord]:
    return [entry.record for entry in RunFolder(run_dir).read_log()]


def finish_summary(troupe: TroupeRun) -> RunSummary:
    """The world's summary completed with what only the launcher knows: each process's exit,
    the start-up time, a failure, an interruption (a summary of the settings alone if the
    world left none)."""
    folder = RunFolder(troupe.run_dir)
    if folder.summary.exists():
        summary = folder.read_summary()
    else:
        summary = RunSummary(
            settings=GameSettings.model_validate_json(folder.settings.read_bytes()),
            outcome="no summary",
        )
    processes = [
        ProcessExit(
            name=c.name,
            pid=c.pid,
            role=c.role,
            robot_id=c.robot_id,
            exit_code=c.process.returncode,
            log=str(c.log_path),
            restarts=[{"pid": pid, "exit_code": code} for pid, code in c.restarts],
        )
        for c in troupe.children
    ]
    ready_at = summary.troupe_ready_at
    completed = summary.model_copy(
        update={
            "processes": processes,
            "startup_seconds": None
            if ready_at is None
            else ready_at - troupe.supervisor.started_at,
            "failure": troupe.failure,
            "interrupted": troupe.interrupted,
        }
    )
    folder.write_summary(completed)
    return completed


def exit_code(troupe: TroupeRun) -> int:
    return troupe.supervisor.exit_code()


def write_run_json(path: Path, summary: RunSummary, records: list[IterationRecord]) -> None:
    """The --json document of a distributed run: the in-process run's shape."""
    document = {
        "settings": summary.settings.model_dump(mode="json"),
        "records": [r.as_json() for r in records],
        "convergence_iteration": summary.convergence_iteration,
        "relearning_iterations": summary.relearning_iterations,
        "lexicon": summary.lexicon,
        "tables": summary.tables,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


def play_to_end(
    settings: GameSettings, options: TroupeOptions, *, who: str, **supervising: Any
) -> tuple[TroupeRun, RunSummary]:
    """Start a troupe, supervise it to its end (`supervising`: supervise's keywords) and
    complete its summary."""
    with Supervisor(options.runs_dir, who=who) as supervisor:
        troupe = start_troupe(settings, options, supervisor)
        supervise(troupe, **supervising)
    return troupe, finish_summary(troupe)
