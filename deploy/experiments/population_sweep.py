"""Population sweeps: one population over many seeds on the batched engine."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from deploy.experiments.sweep import convergence_statistics
from schemas.population import PopulationSettings
from world.engines.batched_population import play_population_batched

#: Seeds per batched call: 64 robots, 200 rounds: 200 seeds 1.14M robot-games/s, 1,000 1.18M,
#: 3,000 1.19M.
CHUNK_SEEDS = 1_000


def convergence_rounds(success: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Per seed (success: rounds x seeds ...), the first round (from 1) from which success
    stays 1; -1 if the last round's is not 1 (world.population.convergence_round, batched)."""
    stays = np.logical_and.accumulate((success >= 1.0)[::-1], axis=0)[::-1]
    first = np.argmax(stays, axis=0) + 1
    return np.where(stays[-1], first, -1).astype(np.int64)


@dataclass
class PopulationSweep:
    settings: PopulationSettings
    seeds: npt.NDArray[np.int64]
    convergence: npt.NDArray[np.int64]
    convergence_by_arena: npt.NDArray[np.int64]
    success: npt.NDArray[np.float64]
    dialects: npt.NDArray[np.int64]
    unsettled: npt.NDArray[np.int64]
    languages: npt.NDArray[np.int64]
    games: int
    wall_seconds: float

    @property
    def robot_games_per_second(self) -> float:
        return self.games * self.settings.game_size / max(self.wall_seconds, 1e-9)

    def as_json(self) -> dict[str, Any]:
        return {
            "settings": self.settings.model_dump(mode="json"),
            "convergence": convergence_statistics(self.convergence),
            "dialects": {
                str(count): int(np.sum(self.dialects == count))
                for count in np.unique(self.dialects)
            },
            "languages": {
                str(count): int(np.sum(self.languages == count))
                for count in np.unique(self.languages)
            },
            "robot_games_per_second": self.robot_games_per_second,
            "games": self.games,
            "wall_seconds": self.wall_seconds,
            "per_seed": [
                {
                    "seed": int(seed),
                    "convergence_round": None if at < 0 else int(at),
                    "convergence_round_by_arena": [
                        None if a < 0 else int(a) for a in self.convergence_by_arena[i]
                    ],
                    "communicative_success": float(self.success[i]),
                    "dialects": int(self.dialects[i]),
                    "unsettled": int(self.unsettled[i]),
                    "languages": int(self.languages[i]),
                }
                for i, (seed, at) in enumerate(zip(self.seeds, self.convergence, strict=True))
            ],
        }


def sweep_population(
    settings: PopulationSettings,
    seeds: int,
    *,
    on_progress: Callable[[int], None] | None = None,
) -> PopulationSweep:
    """Seeds settings.seed .. settings.seed + seeds - 1, CHUNK_SEEDS at a time."""
    all_seeds = np.arange(settings.seed, settings.seed + seeds, dtype=np.int64)
    parts: dict[str, list[Any]] = {k: [] for k in ("at", "by_arena", "success", "d", "u", "l")}
    games = 0
    started = time.perf_counter()
    for start in range(0, seeds, CHUNK_SEEDS):
        chunk = all_seeds[start : start + CHUNK_SEEDS]
        played = play_population_batched(settings, chunk)
        parts["at"].append(convergence_rounds(played.success))
        parts["by_arena"].append(convergence_rounds(played.success_by_arena))
        parts["success"].append(played.success[-1])
        parts["d"].append(played.dialects)
        parts["u"].append(played.unsettled)
        parts["l"].append(played.languages)
        games += played.games
        if on_progress is not None:
            on_progress(start + len(chunk))
    return PopulationSweep(
        settings=settings,
        seeds=all_seeds,
        convergence=np.concatenate(parts["at"]),
        convergence_by_arena=np.concatenate(parts["by_arena"]),
        success=np.concatenate(parts["success"]),
        dialects=np.concatenate(parts["d"]),
        unsettled=np.concatenate(parts["u"]),
        languages=np.concatenate(parts["l"]),
        games=games,
        wall_seconds=time.perf_counter() - started,
    )
