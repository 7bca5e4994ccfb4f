"""The conformance kit: a troupe with one robot of someone else's, held to the protocol's rules.

What someone writing a robot runs first (as PettingZoo's API test is for an environment): a
world and talkbots' other robots on this machine, the outside robot started from a command,
then one verdict per rule of docs/protocol.md, from the run's own files."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from deploy import launch
from deploy.analysis.check import audit_run
from deploy.launch.children import GRACE_SECS
from schemas.processes import TroupeOptions
from schemas.runfiles import LogEntry, RunFolder, RunSummary
from schemas.settings import GameSettings


@dataclass(frozen=True)
class Verdict:
    rule: str
    passed: bool
    detail: str = ""

    def line(self) -> str:
        return f"{'PASS' if self.passed else 'FAIL'} {self.rule}" + (
            f": {self.detail}" if self.detail and not self.passed else ""
        )


def outside_id(settings: GameSettings, role: str) -> str:
    """The robot the outside command plays: the leader, or the last follower."""
    return settings.leader_id if role == "leader" else settings.robot_ids[-1]


def play_with_outside_robot(
    settings: GameSettings, options: TroupeOptions, role: str, command: Sequence[str]
) -> tuple[Path, str, int]:
    """Run the troupe to its end; its folder, the outside robot's id and its exit code."""
    robot_id = outside_id(settings, role)
    with launch.Supervisor(options.runs_dir, who="conformance") as supervisor:
        troupe = launch.start_troupe(
            settings, options, supervisor, outside={robot_id: list(command)}
        )
        launch.supervise(troupe)
        child = next(c for c in troupe.children if c.name == robot_id)
        code = child.process.wait(timeout=GRACE_SECS)
    return troupe.run_dir, robot_id, code


def verdicts(run_dir: Path, robot_id: str, exit_code: int) -> list[Verdict]:
    from world.engines.scalar import play

    folder = RunFolder(run_dir)
    if not folder.summary.exists():
        return [Verdict("the world wrote its summary", False, "no summary.json")]
    summary, records = RunSummary.model_validate_json(folder.summary.read_text()), folder.read_log()
    settings = summary.settings
    counters = summary.robot_counters.get(robot_id, {})
    played = [r for r in records if robot_id not in r.missing]
    found = [
        Verdict(
            "joined: held its token and said ready, so the world began",
            summary.troupe_ready_at is not None and bool(records),
            f"outcome {summary.outcome}, {len(records)} iterations",
        ),
        Verdict(
            "answered every start: the world never paused for it to say ready again",
            summary.paused_seconds == 0,
            f"the world paused {summary.paused_seconds} s",
        ),
        Verdict(
            "acted every iteration",
            len(played) == len(records) == settings.iterations,
            f"acted in {len(played)} of {len(records)}, the game has {settings.iterations}",
        ),
        _learned_from_reinforcement(summary, records, robot_id),
        Verdict(
            "final messages acknowledged: the world holds its table and status",
            robot_id in summary.tables and bool(counters),
            f"table {'in' if robot_id in summary.tables else 'missing'}, "
            f"status {'in' if counters else 'missing'}",
        ),
        _balanced(run_dir),
        Verdict("exited with 0 after the run", exit_code == 0, f"exit code {exit_code}"),
    ]
    expected = [r.as_json() for r in play(settings).records]
    logged = [entry.record.as_json() for entry in records]
    differs = next(
        (i for i, (a, b) in enumerate(zip(logged, expected, strict=False)) if a != b), None
    )
    found.append(
        Verdict(
            "records equal to --in-process (it follows the documented randomness and learner)",
            logged == expected,
            "lengths differ"
            if differs is None
            else f"first difference at iteration {differs + 1}: {logged[differs]} "
            f"against {expected[differs]}",
        )
    )
    return found


def _learned_from_reinforcement(
    summary: RunSummary, records: list[LogEntry], robot_id: str
) -> Verdict:
    """Its final table counts a try per iteration and a success per rewarded one: it learned
    from the team's reinforcement, once each, and from nothing else."""
    table = summary.tables.get(robot_id)
    if table is None:
        return Verdict("learned only from the reinforcement", False, "no final table")
    tries = sum(sum(row) for row in table["tries"])
    successes = sum(sum(row) for row in table["successes"])
    rewarded = sum(r.reinforcement for r in records)
    per = 2 if summary.settings.compositional else 1
    return Verdict(
        "learned only from the reinforcement: a try per iteration, a success per reward",
        tries == per * len(records) and successes == per * rewarded,
        f"{tries:g} tries, {successes:g} successes; {len(records)} iterations, {rewarded} rewarded",
    )


def _balanced(run_dir: Path) -> Verdict:
    audit = audit_run(run_dir)
    return Verdict(
        "counters and tables balance (talkbots check)",
        audit.ok,
        "; ".join(audit.failed[:3]),
    )
