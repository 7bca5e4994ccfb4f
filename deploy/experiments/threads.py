"""CPU and context switches a game, by role and kind of thread, of a running population:
talkbots' or the bench's bare zenoh one.

    python -m deploy.experiments.threads talkbots|bare [--robots 32] [--arenas 4] [--window 5]

It starts the population, lets it settle, reads every thread of its robots, arenas and router
from /proc twice, a window apart, and divides by the games played in the window (the run's
rate times the window). Threads are grouped by name, digits dropped: zenoh's runtimes (rx-N,
tx-N, app-N, acc-N, net-N) and the Python threads ("python", callbacks and main alike). The
figures of docs/benchmarks.md, "A robot's callbacks, cold, in one process".
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

PROC = Path("/proc")
TICKS_PER_SECOND = os.sysconf("SC_CLK_TCK")


@dataclass(frozen=True)
class ThreadTime:
    name: str
    voluntary: int
    forced: int
    cpu_seconds: float


def thread_times(pid: int, proc: Path = PROC) -> dict[int, ThreadTime]:
    """Every thread of a process now; a thread or process gone meanwhile is left out."""
    threads = {}
    try:
        tids = [int(tid) for tid in os.listdir(proc / str(pid) / "task")]
    except OSError:
        return {}
    for tid in tids:
        folder = proc / str(pid) / "task" / str(tid)
        try:
            status = (folder / "status").read_text()
            name = (folder / "comm").read_text().strip()
            fields = (folder / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        switches = dict(re.findall(r"^(\w*ctxt_switches):\s+(\d+)", status, re.MULTILINE))
        threads[tid] = ThreadTime(
            name=name,
            voluntary=int(switches["voluntary_ctxt_switches"]),
            forced=int(switches["nonvoluntary_ctxt_switches"]),
            cpu_seconds=(int(fields[11]) + int(fields[12])) / TICKS_PER_SECOND,
        )
    return threads


def role_of(command_line: str) -> str | None:
    """robot, arena or router, from a process's command line; None for anything else (the
    launcher, the robot starter)."""
    words = command_line.split()
    bare = "bus.bare_population" in words
    if ("population-robot" in words and "--index" in words) or (bare and "robot" in words):
        return "robot"
    if ("arena" in words and "--arena" in words) or (bare and "arena" in words):
        return "arena"
    if "router" in words:
        return "router"
    return None


def descendants(root: int, proc: Path = PROC) -> dict[int, str]:
    """The processes descended from `root` (another run on the machine is not one), with their
    command lines."""
    parents, command_lines = {}, {}
    for entry in os.listdir(proc):
        if not entry.isdigit():
            continue
        try:
            parents[int(entry)] = int(
                (proc / entry / "stat").read_text().rsplit(")", 1)[1].split()[1]
            )
            command_lines[int(entry)] = (proc / entry / "cmdline").read_text().replace("\0", " ")
        except (OSError, IndexError, ValueError):
            continue
    found: set[int] = set()
    frontier = {root}
    while frontier:
        frontier = {pid for pid, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return {pid: command_lines[pid] for pid in found}


def population_processes(root: int, proc: Path = PROC) -> dict[int, str]:
    """The robots, arenas and router among the descendants of `root`, with their roles."""
    roles = {pid: role_of(line) for pid, line in descendants(root, proc).items()}
    return {pid: role for pid, role in roles.items() if role is not None}


Snapshot = dict[int, dict[int, ThreadTime]]
K = TypeVar("K")
V = TypeVar("V")


def read_twice(
    root: int,
    picked: Callable[[int], dict[int, K]],
    read: Callable[[int], V],
    *,
    settle: float,
    window: float,
) -> tuple[dict[int, K], dict[int, V], dict[int, V]]:
    """A running population's processes (`picked` among `root`'s descendants, once it has
    settled), and `read` of each, a window apart."""
    time.sleep(settle)  # a measurement window, not a wait for an event
    processes = picked(root)
    before = {pid: read(pid) for pid in processes}
    time.sleep(window)
    return processes, before, {pid: read(pid) for pid in processes}


def per_game(
    before: Snapshot, after: Snapshot, roles: dict[int, str], games: float
) -> dict[tuple[str, str], tuple[float, float, float]]:
    """(role, thread kind) -> (voluntary switches, forced switches, CPU us) a game, over the
    threads present in both snapshots."""
    sums: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0.0, 0.0, 0.0])
    for pid, threads in after.items():
        for tid, now in threads.items():
            then = before.get(pid, {}).get(tid)
            if then is None:
                continue
            row = sums[(roles[pid], re.sub(r"\d+", "N", now.name))]
            row[0] += now.voluntary - then.voluntary
            row[1] += now.forced - then.forced
            row[2] += now.cpu_seconds - then.cpu_seconds
    return {
        key: (voluntary / games, forced / games, 1e6 * cpu / games)
        for key, (voluntary, forced, cpu) in sorted(sums.items())
    }


def started_population(
    which: str,
    *,
    robots: int,
    arenas: int,
    rounds: int,
    runs_dir: Path,
    tree: Path | None = None,
    env: dict[str, str] | None = None,
) -> subprocess.Popen[str]:
    """The population, run from `tree` (this checkout's code when None)."""
    if which == "talkbots":
        command = [sys.executable, "-m", "deploy.cli", "population", "--robots", str(robots)]
        command += ["--arenas", str(arenas), "--migration", "0.01", "--rounds", str(rounds)]
        command += ["--runs-dir", str(runs_dir)]
    else:
        code = (
            "import json; from deploy.experiments.bare import bare_population as b; "
            f"print(json.dumps(b(robots={robots}, arenas={arenas}, rounds={rounds})))"
        )
        command = [sys.executable, "-c", code]
    if tree is not None:
        env = dict(env if env is not None else os.environ, PYTHONPATH=str(tree))
    return subprocess.Popen(
        command, cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def games_per_second(which: str, output: str, runs_dir: Path) -> float:
    """The run's rate: from its summary.json (talkbots), or the figures the bare population
    prints last."""
    if which == "talkbots":
        (summary,) = runs_dir.glob("*/summary.json")
        return float(json.loads(summary.read_text())["game_iterations_per_second"])
    return float(json.loads(output.strip().splitlines()[-1])["game_iterations_per_second"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("which", choices=["talkbots", "bare"])
    parser.add_argument("--robots", type=int, default=32)
    parser.add_argument("--arenas", type=int, default=4)
    parser.add_argument("--settle", type=float, default=12.0, help="Seconds before the window.")
    parser.add_argument("--window", type=float, default=5.0, help="Seconds between the reads.")
    args = parser.parse_args()
    rounds = 4000 if args.which == "talkbots" else 12000
    with tempfile.TemporaryDirectory(prefix="threads-") as folder:
        runs_dir = Path(folder)
        run = started_population(
            args.which, robots=args.robots, arenas=args.arenas, rounds=rounds, runs_dir=runs_dir
        )
        roles, before, after = read_twice(
            run.pid, population_processes, thread_times, settle=args.settle, window=args.window
        )
        output, _ = run.communicate()
        if run.returncode != 0:
            raise SystemExit(f"threads: the {args.which} population failed:\n{output[-500:]}")
        rate = games_per_second(args.which, output, runs_dir)
    print(f"{args.which}: {rate:,.0f} games/s; a game, by role and thread:")
    for (role, kind), (voluntary, forced, cpu_us) in per_game(
        before, after, roles, rate * args.window
    ).items():
        print(
            f"{role:7} {kind:10} {cpu_us:7,.0f} us CPU, switches {voluntary:5.2f} + {forced:5.2f}"
        )


if __name__ == "__main__":
    main()
