"""Sweeps: one game over many seeds on the batched engine, and their convergence statistics."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from agents.brains import table_memory
from schemas.settings import GameSettings
from world.engines.batched import batchable, play_batched
from world.engines.batched_compositional import compositional_batchable, play_compositional_batched
from world.engines.scalar import GameResult, Troupe, brain_tables, play
from world.lexicon import held_out_success

#: Seeds per batched call: large enough to amortise numpy's per-call cost, small enough that the
#: per-iteration logs (iterations x seeds) stay in cache-friendly sizes. The paper's 2 x 2 sweep
#: on 10,000 seeds: 2,000 a call 2.9M game-iterations/s, 5,000 3.8M, 10,000 3.5M.
CHUNK_SEEDS = 5_000


def convergence_statistics(values: npt.NDArray[np.int64]) -> dict[str, Any]:
    """mean, median, p5, p95, min, max over converged seeds (-1 = did not converge)."""
    converged = values[values >= 0]
    summary: dict[str, Any] = {"not_converged": int(np.sum(values < 0)), "seeds": len(values)}
    if len(converged) == 0:
        return {**summary, **dict.fromkeys(("mean", "median", "p5", "p95", "min", "max"))}
    return {
        **summary,
        "mean": float(np.mean(converged)),
        "median": float(np.median(converged)),
        "p5": float(np.percentile(converged, 5)),
        "p95": float(np.percentile(converged, 95)),
        "min": int(np.min(converged)),
        "max": int(np.max(converged)),
    }


@dataclass
class SweepResult:
    settings: GameSettings
    seeds: npt.NDArray[np.int64]
    convergence: npt.NDArray[np.int64]
    relearning: npt.NDArray[np.int64] | None
    wall_seconds: float
    #: Per seed, the share of held-out combinations the learned language solves.
    generalisation: list[float] | None = None
    #: Per seed, failures after it first converged (batched runs without a task change).
    relapses: npt.NDArray[np.int64] | None = None

    @property
    def game_iterations_per_second(self) -> float:
        return len(self.seeds) * self.settings.iterations / max(self.wall_seconds, 1e-9)

    def as_json(self) -> dict[str, Any]:
        per_seed = []
        for i, seed in enumerate(self.seeds):
            entry: dict[str, Any] = {
                "seed": int(seed),
                "convergence_iteration": _or_none(self.convergence[i]),
            }
            if self.relearning is not None:
                entry["relearning_iterations"] = _or_none(self.relearning[i])
            if self.generalisation is not None:
                entry["held_out_success"] = self.generalisation[i]
            per_seed.append(entry)
        document: dict[str, Any] = {
            "settings": self.settings.model_dump(mode="json", exclude={"seed"}),
            "convergence": convergence_statistics(self.convergence),
            "per_seed": per_seed,
            "wall_seconds": self.wall_seconds,
            "game_iterations_per_second": self.game_iterations_per_second,
            "memory": memory_by_robot(self.settings),
        }
        if self.relearning is not None:
            document["relearning"] = convergence_statistics(self.relearning)
        if self.generalisation is not None:
            document["held_out_success"] = float(np.mean(self.generalisation))
        if self.relapses is not None:
            document["seeds_that_relapsed"] = int(np.sum(self.relapses > 0))
        return document


def memory_by_robot(settings: GameSettings) -> dict[str, dict[str, int]]:
    """Each robot's learner tables: cells, and bytes of the arrays its brain holds."""
    troupe = Troupe.build(settings)
    brains = [troupe.leader, *troupe.followers]
    return {
        robot_id: table_memory(brain)
        for robot_id, brain in zip(settings.robot_ids, brains, strict=True)
    }


def generalisation_of(result: GameResult) -> float | None:
    troupe = result.troupe
    followers = dict(zip(result.settings.robot_ids[1:], troupe.followers, strict=True))
    return held_out_success(
        result.settings,
        leader=brain_tables(troupe.leader),
        word_map=troupe.leader.word_map,
        followers={r: brain_tables(f) for r, f in followers.items()},
    )


def _or_minus_one(value: int | None) -> int:
    return -1 if value is None else value


def _or_none(value: np.int64) -> int | None:
    return None if value < 0 else int(value)


def sweep(
    settings: GameSettings,
    seeds: int,
    *,
    on_progress: Callable[[int], None] | None = None,
) -> SweepResult:
    """Play seeds S..S+seeds-1 (S: the settings' seed) in chunks; `on_progress(done)` after
    each chunk."""
    all_seeds = np.arange(settings.seed, settings.seed + seeds, dtype=np.int64)
    convergence: list[npt.NDArray[np.int64]] = []
    relearning: list[npt.NDArray[np.int64]] = []
    generalisation: list[float] = []
    relapses: list[npt.NDArray[np.int64]] = []
    started = time.perf_counter()
    if compositional_batchable(settings):
        for begin in range(0, seeds, CHUNK_SEEDS):
            batched = play_compositional_batched(settings, all_seeds[begin : begin + CHUNK_SEEDS])
            convergence.append(batched.convergence)
            if batched.relearning is not None:
                relearning.append(batched.relearning)
            generalisation.extend(batched.generalisation or [])
            if on_progress is not None:
                on_progress(begin + len(batched.seeds))
    elif not batchable(settings):
        for done, seed in enumerate(all_seeds, start=1):
            played = play(settings.model_copy(update={"seed": int(seed)}))
            convergence.append(np.array([_or_minus_one(played.convergence_iteration)]))
            if settings.task_change_at is not None:
                relearning.append(np.array([_or_minus_one(played.relearning_iterations)]))
            if settings.held_out_cues:
                generalisation.append(generalisation_of(played) or 0.0)
            if on_progress is not None:
                on_progress(done)
    for begin in range(0, seeds if batchable(settings) else 0, CHUNK_SEEDS):
        chunk = all_seeds[begin : begin + CHUNK_SEEDS]
        result = play_batched(settings, chunk)
        convergence.append(result.convergence)
        if result.relearning is not None:
            relearning.append(result.relearning)
        if result.relapses is not None:
            relapses.append(result.relapses)
        if on_progress is not None:
            on_progress(begin + len(chunk))
    return SweepResult(
        settings=settings,
        seeds=all_seeds,
        convergence=np.concatenate(convergence),
        relearning=np.concatenate(relearning) if relearning else None,
        wall_seconds=time.perf_counter() - started,
        generalisation=generalisation or None,
        relapses=np.concatenate(relapses) if relapses else None,
    )
