"""Half the robots of one population (or the followers of one troupe) changed, half as they
are: their CPU compared.

    python -m deploy.experiments.halves [--tree PATH] [--toggle NAME] [--runs 3] [--robots 32]
        [--troupe]

A lever's effect on a robot is a few percent, and the machine's rate moves by a third from one
run to the next: two runs, one with the lever and one without, cannot tell them apart. Both
halves of one run see the same moment of the machine. The lever is a scratch change in a copy
of the tree (`--tree`) that applies when the environment variable `--toggle` is set, to the
odd robots only (`index % 2`); this starts the population from that tree with the variable set,
reads every robot's CPU (all its threads) twice, a window apart, and prints the odd robots'
CPU over the even ones', run by run. With `--troupe`, a troupe through a router instead, and
its followers (f1, f2, ...: odd and even by their number) are the halves. Without a toggle
in the tree it measures the spread of the method itself (0.97-1.05 over 7 runs of the
population in docs/benchmarks.md, "What a population robot's CPU is made of"; 0.98-1.03 over
3 of the troupe).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from deploy.experiments.threads import (
    PROC,
    descendants,
    games_per_second,
    read_twice,
    role_of,
    started_population,
    thread_times,
)

ROOT = Path(__file__).resolve().parents[2]


def robot_index(command_line: str) -> int | None:
    words = command_line.split()
    if "--index" not in words[:-1]:
        return None
    try:
        return int(words[words.index("--index") + 1])
    except ValueError:
        return None


def follower_index(command_line: str) -> int | None:
    """A troupe follower's number (f7: 7) from its command line."""
    words = command_line.split()
    if "follower" not in words or "--id" not in words[:-1]:
        return None
    name = words[words.index("--id") + 1]
    return int(name[1:]) if name[:1] == "f" and name[1:].isdigit() else None


def followers_by_index(root: int, proc: Path = PROC) -> dict[int, int]:
    """pid -> follower number, for the followers among `root`'s descendants."""
    numbers = {pid: follower_index(line) for pid, line in descendants(root, proc).items()}
    return {pid: number for pid, number in numbers.items() if number is not None}


def started_troupe(
    args: argparse.Namespace, runs_dir: Path, env: dict[str, str]
) -> subprocess.Popen[str]:
    command = [sys.executable, "-m", "deploy.cli", "run", "--robots", str(args.robots)]
    command += ["--words", "2", "--iterations", str(args.iterations), "--seed", "1"]
    command += ["--topology", "router", "--runs-dir", str(runs_dir)]
    env = dict(env, PYTHONPATH=str(args.tree))
    return subprocess.Popen(
        command, cwd=args.tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def iterations_per_second(runs_dir: Path) -> float:
    summaries = list(runs_dir.glob("*/summary.json"))
    if not summaries:
        raise SystemExit(f"halves: the troupe wrote no summary in {runs_dir}")
    return float(json.loads(summaries[0].read_text())["iterations_per_second"])


def robots_by_index(root: int, proc: Path = PROC) -> dict[int, int]:
    """pid -> robot index, for the robots among `root`'s descendants."""
    indices = {
        pid: robot_index(line)
        for pid, line in descendants(root, proc).items()
        if role_of(line) == "robot"
    }
    return {pid: index for pid, index in indices.items() if index is not None}


def process_cpu_seconds(pid: int, proc: Path = PROC) -> float | None:
    threads = thread_times(pid, proc)
    return sum(t.cpu_seconds for t in threads.values()) if threads else None


def odd_over_even(
    before: dict[int, float], after: dict[int, float], indices: dict[int, int]
) -> tuple[float, float, float]:
    """(odd robots' mean CPU seconds, even robots', odd over even) between two reads, over
    the robots read both times."""
    halves: dict[int, list[float]] = {0: [], 1: []}
    for pid, index in indices.items():
        if pid in before and pid in after:
            halves[index % 2].append(after[pid] - before[pid])
    if not halves[0] or not halves[1]:
        raise ValueError("halves: need robots of both parities read twice")
    odd, even = (sum(halves[p]) / len(halves[p]) for p in (1, 0))
    return odd, even, odd / even


def one_run(args: argparse.Namespace) -> str:
    env = dict(os.environ, **({args.toggle: "1"} if args.toggle else {}))
    with tempfile.TemporaryDirectory(prefix="halves-") as folder:
        runs_dir = Path(folder)
        if args.troupe:
            run, picked = started_troupe(args, runs_dir, env), followers_by_index
        else:
            run = started_population(
                "talkbots",
                robots=args.robots,
                arenas=args.arenas,
                rounds=args.rounds,
                runs_dir=runs_dir,
                tree=args.tree,
                env=env,
            )
            picked = robots_by_index
        indices, before, after = read_twice(
            run.pid, picked, process_cpu_seconds, settle=args.settle, window=args.window
        )
        output, _ = run.communicate()
        if run.returncode != 0:
            raise SystemExit(f"halves: the run failed:\n{output[-500:]}")
        if args.troupe:
            rate = f"{iterations_per_second(runs_dir):,.0f} iterations/s"
        else:
            rate = f"{games_per_second('talkbots', output, runs_dir):,.0f} games/s"
    read = {pid: cpu for pid, cpu in before.items() if cpu is not None}
    then = {pid: cpu for pid, cpu in after.items() if cpu is not None}
    odd, even, ratio = odd_over_even(read, then, indices)
    return (
        f"{rate}; a robot's CPU, odd {1000 * odd / args.window:.1f} ms/s, "
        f"even {1000 * even / args.window:.1f}; odd / even {ratio:.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, default=ROOT, help="The tree to run from.")
    parser.add_argument("--toggle", default="", help="The variable the scratch change reads.")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--robots", type=int, default=32)
    parser.add_argument("--arenas", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=4000)
    parser.add_argument("--troupe", action="store_true", help="A troupe's followers instead.")
    parser.add_argument("--iterations", type=int, default=4000, help="The troupe's run.")
    parser.add_argument("--settle", type=float, default=12.0, help="Seconds before the window.")
    parser.add_argument("--window", type=float, default=6.0, help="Seconds between the reads.")
    args = parser.parse_args()
    if not (args.tree / "agents").is_dir():
        parser.error(f"--tree {args.tree}: not a talkbots tree")
    for number in range(1, args.runs + 1):
        print(f"run {number}: {one_run(args)}", flush=True)


if __name__ == "__main__":
    main()
