"""`talkbots check runs/<id>`: an offline audit of a finished run from its log and summary.

- every iteration 1..N is recorded exactly once;
- each recorded reinforcement is what the task says of the recorded actions (a robot recorded
  missing acted wrongly), where the reward is the task's and not the world's physics;
- each robot's final table holds exactly as many tries as the updates the robot counted;
- every radio link's packets and words balance: sent = delivered + dropped, and sent = heard +
  lost + garbled, one word sent per decision the follower made per word of an utterance.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from schemas.runfiles import LogEntry, RunFolder, RunSummary
from schemas.settings import GameSettings
from schemas.task import Task
from world.task import task_reinforcement


@dataclass
class Audit:
    passed: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    def expect(self, ok: bool, what: str, detail: str = "") -> None:
        (self.passed if ok else self.failed).append(what if ok else f"{what}: {detail}")

    @property
    def ok(self) -> bool:
        return not self.failed


def load_run(run_dir: Path) -> tuple[RunSummary, list[LogEntry]]:
    """summary.json and log.jsonl; ValueError naming the file if either is unreadable."""
    folder = RunFolder(run_dir)
    try:
        return folder.read_summary(), folder.read_log()
    except ValueError as error:
        raise ValueError(f"{run_dir}: not a finished run ({error})") from error


def audit_run(run_dir: Path) -> Audit:
    summary, records = load_run(run_dir)
    settings = summary.settings
    audit = Audit()
    _iterations(audit, summary, records)
    _reinforcements(audit, settings, records)
    _tables(audit, settings, summary)
    _radio(audit, settings, summary)
    return audit


def _iterations(audit: Audit, summary: RunSummary, records: list[LogEntry]) -> None:
    numbers = [r.iteration for r in records]
    expected = list(range(1, len(numbers) + 1))
    twice = sorted({n for n in numbers if numbers.count(n) > 1})
    audit.expect(
        numbers == expected,
        f"iterations 1..{len(numbers)} each recorded once",
        f"recorded twice: {twice}" if twice else f"out of order or missing: {numbers[:20]}",
    )
    run = summary.iterations_run
    audit.expect(
        run is None or run == len(numbers),
        "the log holds every iteration the world says it ran",
        f"summary says {run}, the log holds {len(numbers)}",
    )
    absent: dict[str, int] = {}
    for record in records:
        for robot_id in record.missing:
            absent[robot_id] = absent.get(robot_id, 0) + 1
    if absent:
        audit.passed.append(
            "iterations a robot missed: " + ", ".join(f"{r} {n}" for r, n in sorted(absent.items()))
        )


def _reinforcements(audit: Audit, settings: GameSettings, records: list[LogEntry]) -> None:
    judged_by_choice = all(
        t.judge == "choice" for t in (settings.first_task, settings.new_task) if t is not None
    )
    if settings.scenario not in ("paper", "compositional") or not judged_by_choice:
        audit.skipped.append(
            f"reinforcement: scenario {settings.scenario} rewards what the world saw happen"
        )
        return
    wrong = []
    changed: Task | None = None  # by a change-task control, logged where it first judged
    for record in records:
        actions = [record.leader_action, *record.follower_actions]
        done = [None if a < 0 else a for a in actions]
        try:
            changed = record.changed_task() or changed
        except ValueError:
            wrong.append(record.iteration)  # a changed task the audit cannot read
            continue
        task = changed or settings.task_at(record.iteration)
        if task_reinforcement(task, record.cue, done) != record.reinforcement:
            wrong.append(record.iteration)
    audit.expect(
        not wrong,
        f"all {len(records)} reinforcements agree with the task and the recorded actions",
        f"iterations {wrong[:20]} disagree",
    )


def _tables(audit: Audit, settings: GameSettings, summary: RunSummary) -> None:
    if settings.learner.name == "ie-forget":
        audit.skipped.append("table counts: ie-forget fades its counters")
        return
    counters = summary.robot_counters
    for robot_id, table in sorted(summary.tables.items()):
        tries = sum(sum(row) for row in table["tries"])
        updates = counters.get(robot_id, {}).get("updates")
        # A compositional robot updates two tables per reinforcement.
        per_update = 2 if settings.compositional else 1
        audit.expect(
            updates is not None and tries == updates * per_update,
            f"{robot_id}: table tries = updates ({updates})",
            f"the table holds {tries:g} tries",
        )


def _radio(audit: Audit, settings: GameSettings, summary: RunSummary) -> None:
    links = summary.radio_links
    counters = summary.robot_counters
    words = len(settings.radio_vocabularies)
    for link in links:
        name = f"radio {link['sender']}->{link['receiver']}"
        packets = link["packets_delivered"] + link["packets_dropped"]
        audit.expect(
            link["packets_sent"] == packets,
            f"{name}: packets sent = delivered + dropped ({link['packets_sent']})",
            f"{link['packets_sent']} sent, {packets} delivered or dropped",
        )
        outcomes = link["words_heard"] + link["words_lost"] + link["words_garbled"]
        audit.expect(
            link["words_sent"] == outcomes,
            f"{name}: words sent = heard + lost + garbled ({link['words_sent']})",
            f"{link['words_sent']} sent, {outcomes} accounted for",
        )
        decisions = counters.get(link["receiver"], {}).get("decisions")
        audit.expect(
            decisions is not None and link["words_sent"] == decisions * words,
            f"{name}: a word per decision of {link['receiver']} per word of an utterance",
            f"{link['words_sent']} words, {decisions} decisions",
        )
