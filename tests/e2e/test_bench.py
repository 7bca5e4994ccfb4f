import json

import pytest

from tests.helpers import flags, invoke


@pytest.mark.slow
@pytest.mark.integration
@pytest.mark.timeout(300)
def test_bench_prints_and_writes_every_figure(tmp_path):
    # Figures are printed, never asserted against targets: the machine is shared and noisy.
    path = tmp_path / "bench.json"
    plot = tmp_path / "plot.png"
    result = invoke(
        "bench",
        *flags(robots=2, iterations=20, dashboard_repeats=1, repeats=2, json=path, plot=plot),
        *flags(population=4, population_arenas=2),
    )
    assert result.exit_code == 0
    assert "robots | bare it/s | talkbots it/s" in result.output
    figures = json.loads(path.read_text())
    row, through_router = figures["chains"]
    assert (row["robots"], row["topology"]) == (2, "peer")
    assert (through_router["robots"], through_router["topology"]) == (2, "router")
    assert through_router["talkbots"]["iterations_per_second"] > 0
    assert row["bare"]["iterations_per_second"] > 0
    assert row["talkbots"]["iterations_per_second"] > 0
    assert row["talkbots"]["robot_peak_rss_mib_max"] > 0
    assert len(row["runs"]["bare"]) == len(row["runs"]["talkbots"]) == 2
    # zenoh alone held to talkbots' rate: 20 iterations in slots 1/rate apart, so at most
    # 20/19 of it (the slots hold whatever the machine does).
    paced, rate = row["bare_at_talkbots_rate"], row["talkbots"]["iterations_per_second"]
    assert 0 < paced["iterations_per_second"] <= rate * 20 / 19 * 1.001
    assert paced["robot_cpu_us_per_iteration_mean"] > 0
    assert row["talkbots"]["world_cpu_us_per_iteration"] > 0
    assert row["talkbots"]["robot_cpu_us_per_iteration_mean"] > 0
    assert figures["engines"]["batched_game_iterations_per_second"] > 0
    (population,) = figures["populations"]
    assert (population["robots"], population["arenas"]) == (4, 2) and population["best"] > 0
    assert population["bare"]["game_iterations_per_second"] > 0
    assert len(population["bare_runs"]) == len(population["runs"]) == 2
    assert "bare zenoh population" in result.output
    callbacks = figures["callbacks"]
    assert callbacks["games"] > 0 and callbacks["cold_us_per_game"] > 0
    assert callbacks["warm_us_per_game"] > 0
    assert figures["dashboard"]["ratio"] > 0
    assert (tmp_path / "plot.png").stat().st_size > 5_000
