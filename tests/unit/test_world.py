"""The world: physics, sensors, judging from motion, scenarios and context."""

import math

import numpy as np
import pytest

from deploy.experiments.sweep import sweep
from schemas.settings import GameSettings
from schemas.task import Task
from world.engines.scalar import play
from world.judge import observed_action
from world.model import WorldModel
from world.physics import ARENA_WIDTH_M, Arena, zone_at
from world.poses import Pose

SPIN, STRAIGHT, TURN_LEFT, TURN_RIGHT, BACK_UP, STOP = range(6)


def test_a_robot_driven_into_a_wall_reports_a_front_bump_and_stops_at_the_wall():
    arena = Arena(["leader"], seed=0)
    arena.place("leader", Pose(ARENA_WIDTH_M - 0.4, 0.5, 0.0))
    for _ in range(5):
        arena.apply({"leader": STRAIGHT})
    assert arena.motion["leader"].bump_front
    assert not arena.motion["leader"].bump_rear
    assert arena.pose("leader").x_m < ARENA_WIDTH_M - 0.1


def test_backing_into_a_wall_bumps_the_rear():
    arena = Arena(["leader"], seed=0)
    arena.place("leader", Pose(0.3, 0.5, 0.0))
    for _ in range(4):
        arena.apply({"leader": BACK_UP})
    assert arena.motion["leader"].bump_rear and not arena.motion["leader"].bump_front


@pytest.mark.parametrize("action", range(6))
def test_every_action_is_recognised_from_its_motion_in_the_open(action):
    arena = Arena(["leader"], seed=0)
    arena.place("leader", Pose(1.5, 1.0, 0.4))
    before = arena.pose("leader")
    arena.apply({"leader": action})
    assert observed_action(before, arena.pose("leader"), interval_secs=1.0) == action


def test_going_straight_against_a_wall_is_judged_as_not_going_straight():
    arena = Arena(["leader"], seed=0)
    arena.place("leader", Pose(ARENA_WIDTH_M - 0.14, 0.3, 0.0))
    before = arena.pose("leader")
    arena.apply({"leader": STRAIGHT})
    assert observed_action(before, arena.pose("leader"), interval_secs=1.0) == STOP


@pytest.mark.parametrize(("leader_x_m", "reward"), [(1.5, 1), (ARENA_WIDTH_M - 0.14, 0)])
def test_a_motion_judged_task_rewards_what_happened_not_what_was_chosen(leader_x_m, reward):
    settings = GameSettings(
        robots=2,
        words=2,
        iterations=50,
        task=Task(appropriate=((SPIN, SPIN), (STRAIGHT, STRAIGHT)), judge="motion"),
    )
    world = WorldModel(settings, ["leader", "f1"], physics=True)
    iteration, cue = next((i, c) for i in range(1, 50) if (c := world.begin(i)[0]) == 1)
    world.arena.place("leader", Pose(leader_x_m, 0.3, 0.0))
    world.arena.place("f1", Pose(1.5, 1.0, 0.0))
    world.stage = world.arena.poses()
    assert world.conclude(iteration, cue, {"leader": STRAIGHT, "f1": STRAIGHT}) == reward


def test_light_and_heat_follow_the_zones():
    settings = GameSettings(scenario="context-words", robots=2, iterations=40)
    world = WorldModel(settings, ["leader", "f1"], physics=True)
    for iteration in range(1, 41):
        cue, readings = world.begin(iteration)
        lit = readings["f1"].light_level > 0.5
        assert (cue in (0, 1)) == lit
        world.conclude(iteration, cue, {"leader": 0, "f1": 0})


def test_infrared_sees_nearby_robots():
    arena = Arena(["leader", "f1", "f2"], seed=0)
    arena.place("leader", Pose(1.0, 1.0, 0.0))
    arena.place("f1", Pose(1.3, 1.0, 0.0))
    arena.place("f2", Pose(2.5, 0.2, 0.0))
    assert arena.infrared_count("leader") == 1
    assert arena.infrared_count("f2") == 0


def test_sensor_noise_is_seeded():
    settings = GameSettings(scenario="context-words", robots=2, iterations=5, sensor_noise=0.1)
    first = WorldModel(settings, ["leader", "f1"], physics=True).begin(1)[1]
    again = WorldModel(settings, ["leader", "f1"], physics=True).begin(1)[1]
    assert first == again
    assert first["f1"].light_level not in (0.1, 0.9)


def test_same_seed_same_trajectories():
    settings = GameSettings(robots=3, words=2, seed=4, iterations=30)
    assert play(settings, physics=True).poses == play(settings, physics=True).poses
    other = settings.model_copy(update={"seed": 5})
    assert play(settings, physics=True).poses != play(other, physics=True).poses


def test_zones_cover_the_arena():
    assert zone_at(0.5, 1.0).name == "bright"
    assert zone_at(1.5, 1.0).name == "dark"
    assert zone_at(2.5, 1.0).name == "warm"


@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize(
    ("scenario", "iterations"),
    [("paper", 400), ("bright-dark-warm", 1000), ("context-words", 1000)],
)
def test_each_scenario_converges(scenario, iterations):
    settings = GameSettings(scenario=scenario, robots=2, iterations=iterations)
    result = sweep(settings, 10)
    assert np.mean(result.convergence >= 0) >= 0.9


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_context_dependent_words_succeed_where_context_free_ones_cannot():
    with_context = GameSettings(scenario="context-words", robots=2, iterations=1000)
    without = with_context.model_copy(update={"context": False})
    assert np.mean(sweep(with_context, 10).convergence >= 0) >= 0.9
    assert np.all(sweep(without, 10).convergence < 0)


def test_bright_dark_warm_rewards_reaching_the_next_zone():
    settings = GameSettings(scenario="bright-dark-warm", robots=3, iterations=2)
    world = WorldModel(settings, ["leader", "f1", "f2"], physics=True)
    cue, readings = world.begin(1)
    assert cue == 0 and all(r.light_level > 0.5 for r in readings.values())
    assert world.conclude(1, cue, dict.fromkeys(["leader", "f1", "f2"], STRAIGHT)) == 1
    cue, readings = world.begin(2)
    assert cue == 1 and all(r.light_level < 0.5 for r in readings.values())
    assert world.conclude(2, cue, dict.fromkeys(["leader", "f1", "f2"], STRAIGHT)) == 0
    assert math.isclose(world.pose("leader").heading_rad % (2 * math.pi), math.pi, abs_tol=1e-6)
