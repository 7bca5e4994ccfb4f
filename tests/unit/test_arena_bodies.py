"""A population arena's bodies (world/arena_bodies.py): driven by their robots' actions, on
a floor every robot fits, coming and going with the migrants."""

import io
import json
import math

import pytest

from agents.randomness import DecisionSource
from bus.fake import FakeBus, FakeNetwork
from schemas.population import PopulationSettings
from world.arena_bodies import ArenaBodies, entry_pose, floor_size
from world.arena_node import ArenaNode
from world.physics import ROBOT_LENGTH_M, WHEEL_SPEED_M_PER_S

STRAIGHT, STOP = 1, 5


def test_a_robot_driven_straight_moves_a_wheel_speed_along_its_heading_and_others_stand():
    bodies = ArenaBodies(DecisionSource(0), 0, [0, 1], robots=2)
    (x0, y0, heading), still = bodies.stage()
    bodies.played(1, {0: STRAIGHT}, [])
    bodies.move()
    (x1, y1, _), after = bodies.stage()
    assert math.dist((x0, y0), (x1, y1)) == pytest.approx(WHEEL_SPEED_M_PER_S, rel=0.05)
    assert math.atan2(y1 - y0, x1 - x0) == pytest.approx(
        math.remainder(heading, 2 * math.pi), abs=0.05
    )
    assert after == still


def test_every_robot_enters_the_floor_clear_of_the_walls_and_the_floor_grows_with_them():
    assert floor_size(8) == floor_size(32)
    width, height = floor_size(128)
    assert (width, height) == pytest.approx((2 * floor_size(32)[0], 2 * floor_size(32)[1]))
    decisions = DecisionSource(3)
    for robot in range(200):
        pose = entry_pose(decisions, robot, robot % 7, 128)
        assert ROBOT_LENGTH_M <= pose.x_m <= width - ROBOT_LENGTH_M
        assert ROBOT_LENGTH_M <= pose.y_m <= height - ROBOT_LENGTH_M
    assert entry_pose(decisions, 5, 1, 128) != entry_pose(decisions, 5, 2, 128)


def test_a_migrant_leaves_one_floor_and_enters_the_other_where_its_draw_says():
    decisions = DecisionSource(1)
    floors = [
        ArenaBodies(decisions, a, members, robots=4) for a, members in ((0, [0, 2]), (1, [1, 3]))
    ]
    moves = [(2, 0, 1)]
    for floor in floors:
        floor.played(4, {0: STRAIGHT, 2: STRAIGHT, 1: STOP, 3: STOP}, moves)
        floor.move()
    assert [floor.held() for floor in floors] == [[0], [1, 2, 3]]
    arrived = entry_pose(decisions, 2, 4, 4)
    assert floors[1].stage()[1] == pytest.approx(
        [arrived.x_m, arrived.y_m, arrived.heading_rad], abs=1e-4
    )


def test_crowded_robots_push_each_other_but_stay_on_the_floor():
    robots = 32
    bodies = ArenaBodies(DecisionSource(2), 0, range(robots), robots=robots)
    width, height = floor_size(robots)
    for round_ in range(1, 41):
        bodies.played(round_, {r: (r + round_) % 4 for r in range(robots)}, [])
        bodies.move()
    for x, y, _ in bodies.stage():
        assert 0.0 < x < width and 0.0 < y < height


def test_a_resumed_arena_puts_the_bodies_where_its_log_left_them():
    settings = PopulationSettings(robots=4, rounds=3, seed=1)
    log = io.StringIO()
    played = ArenaNode(FakeBus(FakeNetwork()), settings, run="r", arena=0, log_file=log)
    played.action_timeout_secs = 0.01  # nobody plays: every action goes missing
    played.play()
    lines = [json.loads(line) for line in log.getvalue().splitlines()]
    resumed = ArenaNode(FakeBus(FakeNetwork()), settings, run="r", arena=0, logged=lines[:2])
    assert resumed._take_up() == 2
    assert resumed.bodies.held() == lines[1]["members"]
    resumed.bodies.move()
    assert resumed.bodies.stage() == lines[2]["poses"]  # nobody acted: nobody moved
    without = [{**line, "poses": []} for line in lines[:2]]
    with pytest.raises(ValueError, match="round 2 has no poses"):
        ArenaNode(FakeBus(FakeNetwork()), settings, run="r", arena=0, logged=without).play()


def test_the_audit_finds_a_body_off_its_floor_or_without_a_pose(tmp_path):
    from deploy.analysis.population_check import audit_population
    from tests.unit.test_population_nodes import one_arena

    settings = PopulationSettings(robots=4, rounds=6, seed=2)
    _, arena, _, log = one_arena(settings)
    assert arena.wait_for_everyone(timeout_secs=1.0)
    arena.play()
    (tmp_path / "population.json").write_text(settings.model_dump_json())
    lines = [json.loads(line) for line in log.getvalue().splitlines()]

    def audited(lines):
        text = "".join(json.dumps(line) + "\n" for line in lines)
        (tmp_path / "arena-0.jsonl").write_text(text)
        return audit_population(tmp_path)

    assert audited(lines).ok
    lines[2]["poses"][1][0] = floor_size(4)[0] + 0.5
    del lines[4]["poses"][0]
    (failed,) = audited(lines).failed
    assert failed == "every robot held stood on its arena's floor: 2 did not"
