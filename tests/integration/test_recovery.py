"""Robots killed mid-run: the supervisor restarts them, they take up their checkpoints, the run
goes on and its logs pass the offline audit."""

import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from tests.helpers import (
    command_of,
    descendants,
    flags,
    kill_quietly,
    kill_with_descendants,
    line_count,
    start_paced_troupe,
    talkbots,
    wait_until,
)

pytestmark = pytest.mark.integration


def kill_mid_run(tmp_path: Path, marker: str, *flags: str, after: int) -> tuple[Path, dict, int]:
    """Run a paced troupe, SIGKILL the child whose argv holds `marker` once `after`
    iterations are logged, and wait for the run to end well: (run dir, summary, killed pid)."""
    runs = tmp_path / "runs"
    launcher = start_paced_troupe(runs, "--pace", "30", "--run-id", "killed", *flags)
    run_dir = runs / "killed"
    try:
        wait_until(
            lambda: line_count(run_dir / "log.jsonl") >= after,
            timeout_secs=60,
            what=f"{after} iterations",
        )
        victim = next(pid for pid in descendants(launcher.pid) if marker in command_of(pid))
        kill_quietly(victim, signal.SIGKILL)
        assert launcher.wait(timeout=120) == 0, (tmp_path / "launcher.err").read_text()
    finally:
        kill_with_descendants(launcher.pid)
    return run_dir, json.loads((run_dir / "summary.json").read_text()), victim


def logged(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]


def audit_passes(run_dir: Path) -> None:
    audit = subprocess.run(
        talkbots("check", str(run_dir)), capture_output=True, text=True, timeout=60
    )
    assert audit.returncode == 0, audit.stdout
    assert "no findings" in audit.stdout


def restarts_of(summary: dict, name: str) -> list[dict]:
    return next(p for p in summary["processes"] if p["name"] == name)["restarts"]


@pytest.mark.timeout(180)
def test_a_killed_robot_is_restarted_takes_up_its_checkpoint_and_the_run_goes_on(tmp_path):
    run_dir, summary, victim = kill_mid_run(
        tmp_path, " --id f1 ", "--seed", "4", "--iterations", "150", after=40
    )
    assert restarts_of(summary, "f1") == [{"pid": victim, "exit_code": -9}]
    assert summary["world_counters"]["robot_returned"] == 1
    assert summary["robot_counters"]["f1"]["restored"] == 1
    records = logged(run_dir)
    assert [r["iteration"] for r in records] == list(range(1, 151))
    # The world paused while f1 was gone (or played the iteration it died in without it), and
    # f1 acted again after coming back.
    missed = [r["iteration"] for r in records if "f1" in r["missing"]]
    assert summary["paused_seconds"] > 0 or missed
    assert not missed or max(missed) < 150, "f1 never came back"
    assert records[-1]["follower_actions"][0] >= 0
    audit_passes(run_dir)


@pytest.mark.timeout(180)
def test_a_short_soak_kills_every_robot_and_its_logs_pass_the_audit(tmp_path):
    completed = subprocess.run(
        talkbots(
            "soak",
            *flags(robots=3, seconds=12, kill_every=2.5, radio_burst="0.05,0.5"),
            *flags(runs_dir=tmp_path / "runs"),
        ),
        capture_output=True,
        text=True,
        timeout=150,
    )
    assert completed.returncode == 0, completed.stdout + completed.stderr[-3000:]
    kills = [line for line in completed.stdout.splitlines() if " killed " in line]
    assert len(kills) >= 4
    assert {line.split(" killed ")[1].split()[0] for line in kills} == {"leader", "f1", "f2"}
    assert all("acting again after" in line for line in kills[:-1])
    assert completed.stdout.strip().endswith("no findings")


@pytest.mark.timeout(180)
def test_a_killed_router_is_restarted_its_clients_reconnect_and_the_run_resumes(tmp_path):
    run_dir, summary, router = kill_mid_run(
        tmp_path,
        " router --listen ",
        "--seed",
        "6",
        "--iterations",
        "120",
        "--topology",
        "router",
        after=30,
    )
    assert restarts_of(summary, "router") == [{"pid": router, "exit_code": -9}]
    assert summary["outcome"] == "completed"
    assert summary["world_counters"]["robot_returned"] == 3
    audit_passes(run_dir)


@pytest.mark.timeout(180)
def test_a_killed_world_is_restarted_and_takes_the_run_up_from_its_log(tmp_path):
    run_dir, summary, world = kill_mid_run(
        tmp_path, " world --run ", "--seed", "8", "--iterations", "120", after=30
    )
    assert restarts_of(summary, "world") == [{"pid": world, "exit_code": -9}]
    assert summary["outcome"] == "completed"
    assert [r["iteration"] for r in logged(run_dir)] == list(range(1, 121))
    assert "resuming the run after iteration" in (run_dir / "world.log").read_text()
    audit_passes(run_dir)


@pytest.mark.timeout(240)
def test_a_soak_with_kills_of_the_world_and_robots_and_a_partition_passes_the_audit(tmp_path):
    if os.geteuid() != 0 or shutil.which("nft") is None:
        pytest.skip("the partition needs root and nftables (CI runs as root)")
    completed = subprocess.run(
        talkbots(
            "soak",
            *flags(robots=3, seconds=30, kill_every=4, kill_world=True, partition_every=6),
            *flags(partition_secs=11, radio_burst="0.05,0.5", runs_dir=tmp_path / "runs"),
        ),
        capture_output=True,
        text=True,
        timeout=200,
    )
    if completed.returncode == 2 and "--partition-every:" in completed.stderr:
        pytest.skip(completed.stderr.strip().splitlines()[-1])
    assert completed.returncode == 0, completed.stdout + completed.stderr[-3000:]
    out = completed.stdout
    assert "killed world" in out
    partitions = [line for line in out.splitlines() if "partitioned the world" in line]
    assert partitions and all("the troupe played again" in line for line in partitions)
    assert out.strip().endswith("no findings")
