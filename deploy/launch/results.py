"""What a launcher makes of a finished run: its records, its summary completed with the
processes' exits, the --json document."""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

from deploy.launch.local import TroupeRun, start_troupe, supervise
from deploy.launch.supervisor import Supervisor
from schemas.processes import TroupeOptions
from schemas.settings import GameSettings
from world.engines.scalar import IterationRecord


def read_records(run_dir: Path) -> list[IterationRecord]:
    records: list[IterationRecord] = []
    path = run_dir / "log.jsonl"
    if not path.exists():
        return records
    with path.open(encoding="utf-8") as lines:
        for line in lines:
            entry = json.loads(line)
            records.append(IterationRecord.from_json(entry))
    return records


def finish_summary(troupe: TroupeRun) -> dict[str, Any]:
    path = troupe.run_dir / "summary.json"
    summary: dict[str, Any] = (
        json.loads(path.read_text(encoding="utf-8")) if path.exists() else {"outcome": "no summary"}
    )
    summary["processes"] = [
        {
            "name": c.name,
            "pid": c.pid,
            "role": c.role,
            "robot_id": c.robot_id,
            "exit_code": c.process.returncode,
            "log": str(c.log_path),
            "restarts": [{"pid": pid, "exit_code": code} for pid, code in c.restarts],
        }
        for c in troupe.children
    ]
    ready_at = summary.get("troupe_ready_at")
    started_at = troupe.supervisor.started_at
    summary["startup_seconds"] = None if ready_at is None else ready_at - started_at
    summary["failure"] = troupe.failure
    summary["interrupted"] = troupe.interrupted
    path.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return summary


def exit_code(troupe: TroupeRun) -> int:
    return troupe.supervisor.exit_code()


def write_run_json(
    path: Path, summary: dict[str, Any], records: list[IterationRecord], out: IO[str] | None = None
) -> None:
    document = {
        "settings": summary.get("settings"),
        "records": [r.as_json() for r in records],
        "convergence_iteration": summary.get("convergence_iteration"),
        "relearning_iterations": summary.get("relearning_iterations"),
        "lexicon": summary.get("lexicon"),
        "tables": summary.get("tables"),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


def play_to_end(
    settings: GameSettings, options: TroupeOptions, *, who: str, **supervising: Any
) -> tuple[TroupeRun, dict[str, Any]]:
    """Start a troupe, supervise it to its end (`supervising`: supervise's keywords) and
    complete its summary."""
    with Supervisor(options.runs_dir, who=who) as supervisor:
        troupe = start_troupe(settings, options, supervisor)
        supervise(troupe, **supervising)
    return troupe, finish_summary(troupe)
