"""`talkbots bench` as a command: what it measures, and how often, with the measurements
themselves stood in for (tests/e2e/test_bench.py runs the real ones)."""

import json

from deploy.experiments import bench as measure
from tests.helpers import flags, invoke


def chain_row(robots, topology):
    run = {
        "iterations_per_second": 100.0,
        "latency_p50_ms": 1.0,
        "latency_p99_ms": 2.0,
        "startup_seconds": 0.5,
        "robot_peak_rss_mib_max": 40.0,
        "world_cpu_us_per_iteration": 800.0,
        "robot_cpu_us_per_iteration_mean": 300.0,
    }
    bare = {"iterations_per_second": 200.0, "world_cpu_us_per_iteration": 250.0}
    paced = {
        "iterations_per_second": 99.0,
        "world_cpu_us_per_iteration": 330.0,
        "robot_cpu_us_per_iteration_mean": 210.0,
    }
    return {
        "robots": robots,
        "topology": topology,
        "bare": bare,
        "bare_at_talkbots_rate": paced,
        "talkbots": run,
        "ratio": 0.5,
    }


def test_each_population_is_measured_once_however_many_troupe_sizes(monkeypatch, tmp_path):
    played = []

    def population_rate(*, robots, arenas, rounds, runs_dir, repeats):
        played.append((robots, arenas, rounds, repeats))
        bare = {"game_iterations_per_second": 2000.0}
        return {
            "robots": robots,
            "arenas": arenas,
            "runs": [900.0] * repeats,
            "best": 900.0,
            "bare": bare,
            "bare_runs": [2000.0] * repeats,
            "ratio": 0.45,
        }

    def chains(*, robot_counts, **_):
        return [chain_row(robots, "peer") for robots in robot_counts]

    monkeypatch.setattr(measure, "chains", chains)
    monkeypatch.setattr(measure, "population_rate", population_rate)
    monkeypatch.setattr(
        measure,
        "engines",
        lambda **_: {
            "batched_game_iterations_per_second": 1.0,
            "scalar_game_iterations_per_second": 1.0,
            "ratio": 1.0,
        },
    )
    monkeypatch.setattr(
        measure,
        "dashboard_cost",
        lambda **_: {
            "without_dashboard_iterations_per_second": 1.0,
            "with_dashboard_iterations_per_second": 1.0,
            "ratio": 1.0,
            "pair_ratios": [1.0],
            "worst_pair_ratio": 1.0,
        },
    )
    callbacks = {
        "games": 10,
        "warm_us_per_game": 50.0,
        "cold_us_per_game": 250.0,
        "flush_mib": 64,
        "cold_over_warm": 5.0,
    }
    monkeypatch.setattr(measure, "cold_callbacks", lambda: callbacks)
    path = tmp_path / "bench.json"
    argv = flags(robots=2, iterations=50, repeats=2, population=4, json=path)
    result = invoke("bench", *argv, "--robots", "3", "--robots", "8", "--population", "6")
    assert result.exit_code == 0, result.output
    assert played == [(4, 4, 50, 2), (6, 4, 50, 2)]
    assert result.output.count("population of 4 in 4 arenas") == 1
    figures = json.loads(path.read_text())
    assert [p["robots"] for p in figures["populations"]] == [4, 6]
    assert figures["callbacks"] == callbacks
    assert "250 with the caches cold" in result.output
    held = "bare zenoh held to talkbots' rate: 99 it/s, CPU us/iteration world, robot 330, 210"
    assert result.output.count(held) == 3
