"""A population in the dashboard: live (the arenas send it their rounds) and from a finished
run's folder, read back with rerun's own dataframe API."""

import subprocess

import pytest

from tests.helpers import talkbots
from tests.integration.test_dashboard import merged_by, read_recording
from tests.integration.test_population_processes import population_run

pytestmark = pytest.mark.integration


def by_round(path):
    return merged_by(read_recording(path, index="round"), index="round")


@pytest.mark.timeout(300)
def test_the_dashboard_shows_every_round_of_a_population_by_arena_and_dialect(tmp_path):
    flags = ("--robots", "8", "--arenas", "2", "--migration", "0.2", "--rounds", "40")
    played, run_dir = population_run(tmp_path, *flags, "--seed", "3", "--dashboard", "save")
    live = by_round(run_dir / "run.rrd")
    redrawn = tmp_path / "redrawn.rrd"
    done = subprocess.run(
        talkbots("dashboard", "--run-dir", str(run_dir), "--save", str(redrawn)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    replayed = by_round(redrawn)
    moved_at = [r["round"] for r in played["rounds"] if r["migrations"]]
    assert moved_at, "the population should migrate"
    for record in played["rounds"]:
        for shown in (live[record["round"]], replayed[record["round"]]):
            assert shown["/population/dialects:Scalars:scalars"] == [
                float(record["dialects"]),
                float(record["unsettled"]),
            ]
            assert shown["/population/success:Scalars:scalars"][0] == pytest.approx(
                record["success"]
            )
            assert len(shown["/population/robots:Points2D:positions"]) == 8
            arrows = shown.get("/population/robots:Arrows2D:vectors") or []
            assert len(arrows) == len(record["migrations"])
    # Robots speaking one map share a colour; the number of colours is the dialects' (and grey
    # for robots with no complete map).
    last = played["rounds"][-1]
    colours = set(live[last["round"]]["/population/robots:Points2D:colors"])
    assert len(colours) == last["dialects"] + (1 if last["unsettled"] else 0)
