"""The whole troupe as real processes over zenoh on 127.0.0.1, started as a user would."""

import json
import signal
import subprocess
from pathlib import Path

import pytest

from schemas.settings import GameSettings
from tests.helpers import (
    command_of,
    descendants,
    flags,
    kill_quietly,
    kill_with_descendants,
    line_count,
    pids_alive,
    run_troupe,
    start_paced_troupe,
    talkbots,
    wait_until,
)
from world.engines.scalar import play

pytestmark = pytest.mark.integration


def run_dir_of(runs: Path) -> Path:
    (run_dir,) = list(runs.iterdir())
    return run_dir


@pytest.mark.timeout(180)
@pytest.mark.parametrize("robots", [2, 3, 5])
def test_distributed_run_equals_the_in_process_run(tmp_path, robots):
    run = run_troupe(
        tmp_path, "--robots", str(robots), "--words", "3", "--seed", "11", "--iterations", "80"
    )
    document, summary, completed = run.document, run.summary, run
    expected = play(GameSettings(robots=robots, words=3, seed=11, iterations=80))
    assert document["records"] == [r.as_json() for r in expected.records]
    assert document["convergence_iteration"] == expected.convergence_iteration
    assert summary["outcome"] == "completed"
    assert [p["exit_code"] for p in summary["processes"]] == [0] * (robots + 1)
    assert {p["role"] for p in summary["processes"]} == {"world", "leader", "follower"}
    assert summary["iterations_per_second"] > 0
    assert summary["messages"]["world"]["received"]["action"] == 80 * robots
    assert "Leader: cue -> action and word" in completed.stdout
    assert not pids_alive([p["pid"] for p in summary["processes"]])


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_sixteen_robot_processes(tmp_path):
    run = run_troupe(tmp_path, *flags(robots=16, words=2, seed=2, iterations=40), timeout_secs=280)
    expected = play(GameSettings(robots=16, words=2, seed=2, iterations=40))
    assert run.document["records"] == [r.as_json() for r in expected.records]


def wait_for_iterations(tmp_path: Path, launcher: subprocess.Popen[str], count: int) -> Path:
    wait_until(
        lambda: (tmp_path / "runs").exists() and any((tmp_path / "runs").iterdir()),
        timeout_secs=30,
        what="the run folder",
    )
    run_dir = run_dir_of(tmp_path / "runs")
    wait_until(
        lambda: line_count(run_dir / "log.jsonl") >= count,
        timeout_secs=60,
        what=f"{count} iterations",
    )
    return run_dir


@pytest.mark.timeout(120)
def test_ctrl_c_ends_every_process(tmp_path):
    launcher = start_paced_troupe(tmp_path / "runs", "--pace", "20")
    try:
        run_dir = wait_for_iterations(tmp_path, launcher, 3)
        children = descendants(launcher.pid)
        assert len(children) == 5, "the world, the robot starter and three robots"
        launcher.send_signal(signal.SIGINT)
        assert launcher.wait(timeout=60) == 130
        assert not pids_alive(children)
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["interrupted"] is True
        assert summary["outcome"] == "stopped"
    finally:
        kill_with_descendants(launcher.pid)


@pytest.mark.timeout(120)
def test_without_restarts_a_killed_robot_ends_the_run_with_no_orphans(tmp_path):
    launcher = start_paced_troupe(tmp_path / "runs", "--pace", "20", "--restart", "never")
    try:
        run_dir = wait_for_iterations(tmp_path, launcher, 3)
        summary_pids = descendants(launcher.pid)
        assert len(summary_pids) == 5, "the world, the robot starter and three robots"
        f1 = next(pid for pid in summary_pids if " --id f1 " in command_of(pid))
        kill_quietly(f1, signal.SIGKILL)
        assert launcher.wait(timeout=60) == 1
        assert not pids_alive(summary_pids)
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["failure"].startswith(f"f1 (pid {f1}) exited with -9")
    finally:
        kill_with_descendants(launcher.pid)


@pytest.mark.timeout(180)
def test_a_troupe_of_clients_through_a_router_equals_the_in_process_run(tmp_path):
    run = run_troupe(tmp_path, *flags(robots=3, words=2, seed=5, iterations=60, topology="router"))
    expected = play(GameSettings(robots=3, words=2, seed=5, iterations=60))
    assert run.document["records"] == [r.as_json() for r in expected.records]
    assert [p["role"] for p in run.summary["processes"]][:2] == ["router", "world"]
    assert not pids_alive([p["pid"] for p in run.summary["processes"]])


def test_a_router_needs_somewhere_to_listen():
    completed = subprocess.run(talkbots("router"), capture_output=True, text=True, timeout=60)
    assert completed.returncode == 2
    assert "give --listen ENDPOINT" in completed.stderr


@pytest.mark.timeout(180)
def test_lexicon_prints_a_runs_language_and_its_metrics(tmp_path):
    run = run_troupe(
        tmp_path, "--robots", "2", "--words", "2", "--seed", "7", "--iterations", "100"
    )
    completed = subprocess.run(
        talkbots("lexicon", str(run.run_dir)), capture_output=True, text=True, timeout=60
    )
    assert completed.returncode == 0, completed.stderr
    assert "Leader: cue -> action and word" in completed.stdout
    for metric in (
        "communicative_success",
        "topographic_similarity",
        "context_independence",
        "mutual_information_bits",
    ):
        assert metric in completed.stdout
    assert "communicative_success            1.000" in completed.stdout


def test_lexicon_of_something_that_is_not_a_run_is_one_line(tmp_path):
    completed = subprocess.run(
        talkbots("lexicon", str(tmp_path)), capture_output=True, text=True, timeout=60
    )
    assert completed.returncode == 2
    assert completed.stderr.startswith(f"talkbots: error: {tmp_path}: not a finished run")
    assert len(completed.stderr.strip().splitlines()) == 1


@pytest.mark.timeout(120)
def test_a_troupe_started_by_hand_finds_its_world_by_the_endpoint_it_prints(tmp_path):
    """`talkbots settings` writes the game, `talkbots world` says where it listens (stdout,
    the run folder, --endpoint-file), robots started by hand connect there, the run ends."""
    game = tmp_path / "game.json"
    made = subprocess.run(
        talkbots("settings", "--robots", "3", "--iterations", "25", "--out", str(game)),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert made.returncode == 0, made.stderr
    runs, endpoint_file = tmp_path / "runs", tmp_path / "endpoint"
    world = subprocess.Popen(
        talkbots(
            *("world", "--run", "byhand", "--settings", str(game), "--runs-dir", str(runs)),
            *("--endpoint-file", str(endpoint_file)),
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    robots: list[subprocess.Popen[str]] = []
    try:
        assert world.stdout is not None
        printed = world.stdout.readline().split()
        assert printed[:3] == ["world", "listening", "on"]
        endpoint = endpoint_file.read_text().strip()
        assert printed[3] == endpoint and endpoint.startswith("tcp/127.0.0.1:")
        assert (runs / "byhand" / "endpoint").read_text().strip() == endpoint
        for robot_id, role in (("leader", "leader"), ("f1", "follower"), ("f2", "follower")):
            command = ("robot", "--id", robot_id, "--role", role, "--run", "byhand")
            robots.append(
                subprocess.Popen(
                    talkbots(*command, "--connect", endpoint),
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        assert world.wait(timeout=90) == 0
        assert [robot.wait(timeout=30) for robot in robots] == [0, 0, 0]
        summary = json.loads((runs / "byhand" / "summary.json").read_text())
        assert summary["iterations_run"] == 25 and summary["outcome"] == "completed"
    finally:
        for process in (world, *robots):
            kill_quietly(process.pid, signal.SIGKILL)


@pytest.mark.timeout(180)
def test_a_troupe_with_ids_of_its_own_plays_the_in_process_run(tmp_path):
    """The settings' roster names the robots (the leader first); the radio goes on the
    leader's own key and the links carry the roster's names."""
    roster = ("boss", "ann", "bob")
    flags_ = [arg for robot_id in roster for arg in ("--roster", robot_id)]
    run = run_troupe(tmp_path, "--robots", "3", *flags_, "--seed", "5", "--iterations", "40")
    settings = GameSettings.model_validate_json(json.dumps(run.document["settings"]))
    assert settings.robot_ids == list(roster)
    assert run.document["records"] == [r.as_json() for r in play(settings).records]
    links = {(link["sender"], link["receiver"]) for link in run.summary["radio"]["links"]}
    assert links == {("boss", "ann"), ("boss", "bob")}
    assert {path.stem for path in run.run_dir.glob("*.log")} >= {*roster, "world"}


@pytest.mark.timeout(60)
def test_a_world_that_cannot_write_its_endpoint_file_says_so_in_one_line(tmp_path):
    game = tmp_path / "game.json"
    game.write_text(GameSettings(robots=2, iterations=5).model_dump_json())
    nowhere = tmp_path / "no-such-folder" / "endpoint"
    world = subprocess.run(
        talkbots(
            *("world", "--run", "r", "--settings", str(game), "--runs-dir", str(tmp_path)),
            *("--endpoint-file", str(nowhere), "--start-timeout", "5"),
        ),
        capture_output=True,
        text=True,
        timeout=50,
    )
    assert world.returncode != 0
    assert f"--endpoint-file {nowhere}" in world.stderr and "Traceback" not in world.stderr
