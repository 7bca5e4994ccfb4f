"""The offline audit finds what is wrong with a run's log and summary, and nothing in a good one."""

import json

import pytest

from deploy.analysis.check import audit_run
from schemas.names import robot_ids
from schemas.radio import RadioFaults, RadioSettings
from schemas.settings import GameSettings
from world.engines.scalar import play, tables


def write_run(run_dir, settings):
    """A run folder as the world leaves it, from an in-process run."""
    result = play(settings)
    run_dir.mkdir()
    lines = []
    for record in result.records:
        line = record.as_json()
        line["missing"] = []
        lines.append(json.dumps(line))
    (run_dir / "log.jsonl").write_text("\n".join(lines) + "\n")
    ids = robot_ids(settings.robots)
    links = [
        {"sender": "leader", "receiver": r, **link.stats.as_dict()}
        for r, link in zip(ids[1:], result.troupe.links, strict=True)
    ]
    counters = {r: {"updates": settings.iterations, "decisions": settings.iterations} for r in ids}
    summary = {
        "settings": settings.model_dump(mode="json"),
        "iterations_run": settings.iterations,
        "tables": tables(result.troupe),
        "robot_counters": counters,
        "radio": {"links": links},
    }
    (run_dir / "summary.json").write_text(json.dumps(summary))


@pytest.fixture
def run_dir(tmp_path):
    radio = RadioSettings(default=RadioFaults(drop=0.2, duplicate=0.1))
    write_run(tmp_path / "run", GameSettings(robots=3, words=2, seed=4, iterations=60, radio=radio))
    return tmp_path / "run"


def test_a_good_run_has_no_findings(run_dir):
    audit = audit_run(run_dir)
    assert audit.ok, audit.failed
    assert len(audit.passed) >= 9


def test_an_iteration_recorded_twice_is_found(run_dir):
    lines = (run_dir / "log.jsonl").read_text().splitlines()
    (run_dir / "log.jsonl").write_text("\n".join([*lines[:10], lines[9], *lines[10:]]) + "\n")
    (finding, *_) = audit_run(run_dir).failed
    assert "recorded twice: [10]" in finding


def test_a_reinforcement_the_task_does_not_give_is_found(run_dir):
    lines = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    lines[20]["reinforcement"] = 1 - lines[20]["reinforcement"]
    (run_dir / "log.jsonl").write_text("\n".join(json.dumps(line) for line in lines) + "\n")
    assert audit_run(run_dir).failed == [
        "all 60 reinforcements agree with the task and the recorded actions: "
        "iterations [21] disagree"
    ]


def test_a_table_with_more_tries_than_updates_and_unbalanced_packets_are_found(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    summary["tables"]["f1"]["tries"][0][0] += 1
    summary["radio"]["links"][1]["packets_dropped"] += 1
    (run_dir / "summary.json").write_text(json.dumps(summary))
    failed = audit_run(run_dir).failed
    assert [f.split(":")[0] for f in failed] == ["f1", "radio leader->f2"]


def test_a_changed_task_the_audit_cannot_read_is_a_finding_not_a_crash(run_dir):
    lines = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    lines[30]["task_override"] = {"appropriate": "spin"}
    (run_dir / "log.jsonl").write_text("\n".join(json.dumps(line) for line in lines) + "\n")
    assert audit_run(run_dir).failed == [
        "all 60 reinforcements agree with the task and the recorded actions: "
        "iterations [31] disagree"
    ]


def test_a_log_line_that_is_not_an_entry_is_named_not_a_crash(run_dir):
    with (run_dir / "log.jsonl").open("a") as log:
        log.write('{"iteration": "sixty-one"}\n')
    with pytest.raises(ValueError, match=r"not a finished run .*log.jsonl:61: not a log entry"):
        audit_run(run_dir)
