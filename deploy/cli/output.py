"""How commands print: a console wide enough for the trace table, JSON documents on disk."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    # Robot processes never come here; rich is imported only where it is used.
    from rich.console import Console


def wide_console() -> Console:
    """A console at least as wide as the trace table, so a piped run does not fold its rows."""
    from rich.console import Console

    return Console(width=max(Console().width, 120))


def write_json(path: Path, document: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


Result = TypeVar("Result")


def over_seeds(seeds: int, work: Callable[[Callable[[int], None]], Result]) -> Result:
    """Run `work` (given a callback for the seeds done so far) under a progress bar."""
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as progress:
        bar = progress.add_task("seeds", total=seeds)
        return work(lambda done: progress.update(bar, completed=done))


def print_convergence(out: Console, stats: dict[str, Any], seeds: int, label: str) -> None:
    """A sweep's convergence statistics in a line (or that no seed converged)."""
    if stats["mean"] is None:
        out.print(f"no seed converged ({stats['not_converged']} of {seeds})")
        return
    out.print(
        f"{label}: mean {stats['mean']:.1f}, median {stats['median']:.0f}, "
        f"p5 {stats['p5']:.0f}, p95 {stats['p95']:.0f}, min {stats['min']}, "
        f"max {stats['max']}, not converged {stats['not_converged']}"
    )
