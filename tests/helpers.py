"""Shared test helpers: waiting on a condition with a deadline, and process bookkeeping."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def wait_until(condition: Callable[[], bool], *, timeout_secs: float, what: str) -> None:
    """Block until `condition()` holds; fail the test naming `what` after the timeout."""
    deadline = time.monotonic() + timeout_secs
    pause = threading.Event()
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_secs} s waiting for {what}")
        pause.wait(0.05)


def children_of(pid: int) -> list[int]:
    """PIDs whose parent is `pid`, read from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        # The command name may hold spaces; the fields after its closing parenthesis do not.
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == pid:
            found.append(int(entry.name))
    return found


def descendants(pid: int) -> list[int]:
    """PIDs below `pid` (a launcher's robots are children of its robot starter)."""
    found = []
    for child in children_of(pid):
        found += [child, *descendants(child)]
    return found


def command_of(pid: int) -> str:
    """A process's command line, its arguments joined by spaces ("" once it is gone)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def is_running(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def line_count(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def pids_alive(pids: list[int]) -> list[int]:
    return [pid for pid in pids if is_running(pid)]


def kill_quietly(pid: int, signum: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signum)


def kill_with_descendants(pid: int) -> None:
    """SIGKILL a launcher and, by PID, everything it started: a test that failed midway
    leaves no router or robot behind (a killed launcher ends nothing itself)."""
    for found in [*descendants(pid), pid]:
        kill_quietly(found, signal.SIGKILL)


@dataclass
class TroupeResult:
    """What `talkbots run` (distributed) left behind: its --json document and summary.json."""

    document: dict[str, Any]
    summary: dict[str, Any]
    run_dir: Path
    stdout: str


def talkbots(*args: str) -> list[str]:
    """The argv that runs the talkbots CLI with this interpreter."""
    return [sys.executable, "-m", "deploy.cli", *args]


def start_paced_troupe(runs: Path, *flags: str, pace: str | None = "10") -> subprocess.Popen[str]:
    """A 3-robot troupe at a pace a test can watch (None: the default, unpaced), running until
    it is stopped. Its stderr goes to launcher.err beside `runs` (a pipe nobody reads could
    fill and stall it)."""
    runs.parent.mkdir(parents=True, exist_ok=True)
    paced = () if pace is None else ("--pace", pace)
    with (runs.parent / "launcher.err").open("w") as errors:
        return subprocess.Popen(
            talkbots(
                "run",
                "--robots",
                "3",
                "--words",
                "2",
                *paced,
                "--iterations",
                "10000000",
                "--runs-dir",
                str(runs),
                *flags,
            ),
            stdout=subprocess.DEVNULL,
            stderr=errors,
            text=True,
        )


def run_troupe(tmp_path: Path, *flags: str, timeout_secs: float = 150) -> TroupeResult:
    """Run a whole troupe as a user would, in its own runs folder under tmp_path."""
    out = tmp_path / "run.json"
    runs = tmp_path / "runs"
    completed = subprocess.run(
        talkbots("run", *flags, "--runs-dir", str(runs), "--json", str(out)),
        capture_output=True,
        text=True,
        timeout=timeout_secs,
    )
    assert completed.returncode == 0, completed.stderr
    (run_dir,) = list(runs.iterdir())
    return TroupeResult(
        document=json.loads(out.read_text()),
        summary=json.loads((run_dir / "summary.json").read_text()),
        run_dir=run_dir,
        stdout=completed.stdout,
    )


def flags(**values: object) -> list[str]:
    """Command-line flags from keywords: robots=3 is --robots 3, kill_world=True --kill-world."""
    argv: list[str] = []
    for name, value in values.items():
        flag = "--" + name.replace("_", "-")
        argv += [flag] if value is True else [flag, str(value)]
    return argv


def invoke(*argv: str) -> Any:
    """Run the talkbots command line in this process, as click's test runner does."""
    from click.testing import CliRunner

    from deploy.cli import main

    return CliRunner().invoke(main, list(argv), catch_exceptions=False)


def finished_run(tmp_path: Path, run_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """A finished run's --json document (tmp_path/run.json) and its summary.json."""
    document = json.loads((tmp_path / "run.json").read_text())
    return document, json.loads((run_dir / "summary.json").read_text())
