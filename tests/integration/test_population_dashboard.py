"""A population in the dashboard: live (the arenas send it their rounds) and from a finished
run's folder, read back with rerun's own dataframe API."""

import subprocess

import pytest

from deploy.watch.population_view import CELL, GAP
from tests.helpers import talkbots
from tests.integration.test_dashboard import merged_by, read_recording
from tests.integration.test_population_processes import population_run
from world.arena_bodies import floor_size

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
    arena_of, moved_before = [robot % 2 for robot in range(8)], []
    # Eight robots: a grid of 3 x 3 cells, one cell a metre of the floor (3 m across).
    assert floor_size(8)[0] == 3 * CELL
    for record, stage in zip(played["rounds"], played["stages"], strict=True):
        standing = {}
        for arena, poses in enumerate(stage):
            held = [robot for robot, here in enumerate(arena_of) if here == arena]
            for robot, (x_m, y_m, _) in zip(held, poses, strict=True):
                standing[robot] = (arena * (3 * CELL + GAP) + x_m, y_m)
        for shown in (live[record["round"]], replayed[record["round"]]):
            assert shown["/population/dialects:Scalars:scalars"] == [
                float(record["dialects"]),
                float(record["unsettled"]),
            ]
            assert shown["/population/success:Scalars:scalars"][0] == pytest.approx(
                record["success"]
            )
            # Each robot where its body stood as the round began; an arrow for each robot that
            # moved after the round before, to where it entered its new arena.
            drawn = shown["/population/robots:Points2D:positions"]
            flat = [value for robot in range(8) for value in standing[robot]]
            assert [value for point in drawn for value in point] == pytest.approx(flat, abs=1e-4)
            arrows = shown.get("/population/robots:Arrows2D:vectors") or []
            assert len(arrows) == len(moved_before)
        moved_before = record["migrations"]
        for robot, _, to in moved_before:
            arena_of[robot] = to
    # Robots speaking one map share a colour; the number of colours is the dialects' (and grey
    # for robots with no complete map).
    last = played["rounds"][-1]
    colours = set(live[last["round"]]["/population/robots:Points2D:colors"])
    assert len(colours) == last["dialects"] + (1 if last["unsettled"] else 0)
