"""Every launcher ends every process it started on SIGINT, SIGTERM and SIGHUP (as Ctrl-C, a
service manager and a closed terminal end it), and its run folder says so."""

import json
import signal
import subprocess
from pathlib import Path

import pytest

from deploy.launch import free_port
from tests.helpers import (
    command_of,
    descendants,
    kill_quietly,
    line_count,
    pids_alive,
    talkbots,
    wait_until,
)

pytestmark = pytest.mark.integration
SIGNALS = [signal.SIGINT, signal.SIGTERM, signal.SIGHUP]
#: A game long enough to be signalled mid-run, slow enough not to load the machine.
ENDLESS = ["--robots", "3", "--words", "2", "--iterations", "100000"]
POPULATION = ["--robots", "4", "--arenas", "2", "--rounds", "100000"]
#: A troupe's log, a population's first arena's.
LOGS = ("log.jsonl", "arena-0.jsonl")


def solo_plan(tmp_path: Path) -> Path:
    """A plan of one host running the world and three robots, paced so it runs for hours."""
    path = tmp_path / "plan.toml"
    path.write_text(
        f'run = "solo"\npace = 20\n\n[game]\nrobots = 3\nwords = 2\niterations = 100000\n\n'
        f'[[hosts]]\nname = "solo"\nlisten = ["tcp/127.0.0.1:{free_port()}"]\nworld = true\n'
        'robots = ["leader", "f1", "f2"]\n'
    )
    return path


def launcher_argv(launcher: str, tmp_path: Path) -> tuple[list[str], Path, str]:
    """argv, the run folder it plays in and the name of its record of how it ended."""
    runs = tmp_path / "runs"
    if launcher == "run":
        argv = ["run", *ENDLESS, "--pace", "20", "--run-id", "r", "--dashboard", "save"]
        return talkbots(*argv, "--runs-dir", str(runs)), runs / "r", "ended-run.json"
    if launcher == "population":
        argv = ["population", *POPULATION, "--pace", "20", "--run-id", "p", "--dashboard", "save"]
        return talkbots(*argv, "--runs-dir", str(runs)), runs / "p", "ended-population.json"
    if launcher == "soak":
        argv = ["soak", "--robots", "3", "--words", "2", "--seconds", "600", "--kill-every", "300"]
        return talkbots(*argv, "--runs-dir", str(runs)), runs, "ended-soak.json"
    plan = solo_plan(tmp_path)
    share = ["--host", "solo"] if launcher == "launch" else ["--ssh"]
    record = "ended-launch-solo.json" if launcher == "launch" else "ended-launch-ssh.json"
    return talkbots("launch", str(plan), *share, "--runs-dir", str(runs)), runs / "solo", record


def run_folder(where: Path) -> Path:
    """The run's folder: `where` itself, or the one folder in it (a soak names its run)."""
    if any((where / log).exists() for log in LOGS):
        return where
    found = [p for p in where.glob("*") if any((p / log).exists() for log in LOGS)]
    return found[0] if where.exists() and found else where


def played(folder: Path) -> int:
    """Iterations (or a population's rounds) in the run's log so far."""
    return max(line_count(folder / log) for log in LOGS)


def record_of(where: Path, record: str) -> Path:
    """A launcher's record of how it ended: in its run's folder, or in the runs folder (a
    population's launcher writes it there)."""
    folder = run_folder(where)
    return folder / record if (folder / record).exists() else folder.parent / record


@pytest.mark.timeout(150)
@pytest.mark.parametrize("launcher", ["run", "population", "launch", "launch-ssh", "soak"])
@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_a_signal_to_a_launcher_ends_every_process_of_its_run(tmp_path, launcher, signum):
    argv, where, record = launcher_argv(launcher, tmp_path)
    with (tmp_path / "launcher.err").open("w") as errors:
        process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=errors)
    started: list[int] = []
    try:
        wait_until(
            lambda: played(run_folder(where)) >= 5,
            timeout_secs=90,
            what="the run's first iterations",
        )
        started = descendants(process.pid)
        assert len(started) >= 4, "a world and three robots at least"
        if launcher in ("run", "population"):
            assert any("dashboard" in command_of(pid) for pid in started), "its dashboard too"
        process.send_signal(signum)
        process.wait(timeout=60)
        wait_until(lambda: not pids_alive(started), timeout_secs=10, what="every child to end")
    finally:
        for pid in [process.pid, *started]:
            kill_quietly(pid, signal.SIGKILL)
    ended = json.loads(record_of(where, record).read_text())
    assert (ended["how"], ended["signal"]) == ("signal", signal.Signals(signum).name)
