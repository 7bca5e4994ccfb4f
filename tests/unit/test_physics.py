"""The arena's steps call chipmunk directly (world/steering.py), in C where `make` built its
loop and in Python otherwise: the bodies must move exactly as they do through pymunk's own
Python API, contacts and bump switches included."""

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pymunk
import pymunk._chipmunk
import pytest

import world.physics
import world.steering
from world.physics import Arena, bump_side
from world.steering import NATIVE_LIBRARY, Driven, load_native_steps, stepping


@contextmanager
def stepping_by_pymunk(
    space: pymunk.Space, driven: list[Driven]
) -> Iterator[Callable[[int, float], None]]:
    def advance(steps: int, dt: float) -> None:
        for _ in range(steps):
            for body, control, forward in driven:
                heading = body.rotation_vector
                control.velocity = (heading.x * forward, heading.y * forward)
            space.step(dt)

    yield advance


class ArenaByPymunk(Arena):
    """The arena as it was written against pymunk's API alone."""

    def _on_touch(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        sides = []
        for shape in arbiter.shapes:
            robot_id = self.robot_of_shape.get(shape)
            if robot_id is None:
                continue
            body = self.bodies[robot_id]
            for point in arbiter.contact_point_set.points:
                sides.append((robot_id, bump_side(body.world_to_local(point.point_a))))
        self._release(arbiter.shapes)
        self.touching[arbiter.shapes] = sides
        self.pressing.update(sides)


@pytest.mark.timeout(10)
def test_make_built_the_arenas_c_loop_and_the_arena_steps_with_it():
    assert NATIVE_LIBRARY.exists(), "make builds world/_steering.so from world/steering.c"
    assert world.steering.native_steps is not None


@pytest.mark.timeout(10)
def test_a_library_missing_or_without_the_loop_leaves_the_arena_stepping_in_python(tmp_path):
    assert load_native_steps(tmp_path / "_steering.so") is None
    # A shared library that loads but holds no such loop: pymunk's own.
    assert load_native_steps(Path(pymunk._chipmunk.__file__)) is None


@pytest.mark.timeout(60)
@pytest.mark.parametrize("loop", ["c", "python"])
@pytest.mark.parametrize("robots", [3, 32])
def test_chipmunk_called_directly_moves_the_bodies_as_pymunks_api_does(robots, loop, monkeypatch):
    if loop == "python":
        monkeypatch.setattr(world.steering, "native_steps", None)
    else:
        assert world.steering.native_steps is not None
    ids = [f"r{i}" for i in range(robots)]
    draws = np.random.default_rng(robots)
    intervals = [
        dict(zip(ids, draws.integers(0, 6, robots).tolist(), strict=True)) for _ in range(40)
    ]
    direct = Arena(ids, seed=3)
    with monkeypatch.context() as patched:
        patched.setattr(world.physics, "stepping", stepping_by_pymunk)
        reference = ArenaByPymunk(ids, seed=3)
        reference_runs = []
        for actions in intervals:
            reference.apply(actions)
            reference_runs.append((reference.poses(), dict(reference.motion)))
    bumped = 0
    for actions, (poses, motion) in zip(intervals, reference_runs, strict=True):
        direct.apply(actions)
        assert direct.poses() == poses
        assert direct.motion == motion
        bumped += sum(
            m.bump_front or m.bump_rear or m.bump_left or m.bump_right for m in motion.values()
        )
    assert bumped > 0  # the contact callbacks ran


@pytest.mark.timeout(10)
def test_a_callback_that_changes_the_space_during_an_interval_is_an_error():
    arena = Arena(["r0"], seed=0)
    with (
        pytest.raises(RuntimeError, match="changed the space"),
        stepping(arena.space, []) as advance,
    ):
        advance(1, 0.05)
        arena.space.add(pymunk.Body(1.0, 1.0))  # what a callback adding a body would do


@pytest.mark.timeout(60)
@pytest.mark.parametrize("loop", ["c", "python"])
def test_without_bump_switches_the_bodies_move_exactly_as_with_them(loop, monkeypatch):
    if loop == "python":
        monkeypatch.setattr(world.steering, "native_steps", None)
    ids = [f"r{i}" for i in range(32)]
    draws = np.random.default_rng(7)
    switched, bare = Arena(ids, seed=5), Arena(ids, seed=5, bump_switches=False)
    bumped = 0
    for _ in range(40):
        actions = dict(zip(ids, draws.integers(0, 6, len(ids)).tolist(), strict=True))
        switched.apply(actions)
        bare.apply(actions)
        assert bare.poses() == switched.poses()
        bumped += sum(m.bump_front or m.bump_rear for m in switched.motion.values())
        assert not any(m.bump_front or m.bump_rear for m in bare.motion.values())
    assert bumped > 0  # the robots did touch
