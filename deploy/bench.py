"""`talkbots bench`: figures that compare, measured side by side in one run of the command."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

from deploy import launch
from schemas.settings import GameSettings


def distributed_rate(settings: GameSettings, *, dashboard: str, runs_dir: Path) -> float:
    """Iterations per second of one distributed run, as its world measured it."""
    troupe = launch.start_troupe(
        settings, runs_dir=runs_dir, dashboard=dashboard, log_level="WARNING"
    )
    launch.supervise(troupe)
    summary = launch.finish_summary(troupe)
    if launch.exit_code(troupe) != 0 or not summary.get("iterations_per_second"):
        raise RuntimeError(f"benchmark run {troupe.run_id} failed: {summary.get('failure')}")
    return float(summary["iterations_per_second"])


def dashboard_cost(*, robots: int, iterations: int, repeats: int) -> dict[str, Any]:
    """The iteration rate with and without a dashboard saving to a file, alternated."""
    settings = GameSettings(robots=robots, words=2, iterations=iterations, seed=1)
    without, with_dashboard = [], []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            without.append(distributed_rate(settings, dashboard="none", runs_dir=Path(folder)))
            with_dashboard.append(
                distributed_rate(settings, dashboard="save", runs_dir=Path(folder))
            )
    best_without, best_with = max(without), max(with_dashboard)
    return {
        "robots": robots,
        "iterations": iterations,
        "without_dashboard_iterations_per_second": best_without,
        "with_dashboard_iterations_per_second": best_with,
        "ratio": best_with / best_without,
        "runs": {"without": without, "with": with_dashboard},
    }


def write(path: Path, figures: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")
