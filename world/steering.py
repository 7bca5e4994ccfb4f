"""What runs at every physics step of an interval: each driven robot's wheels (its kinematic
control body) steered along its heading, which walls and other robots may have turned, then
chipmunk's step.

Both call chipmunk through pymunk's own cffi library, not through pymunk's Python API: the
interval's steps were more than half of the world's CPU, and most of that was pymunk's Python
around each call (a Vec2d built for every heading read, a `__setattr__` hook and an assert for
every velocity set, the wrapper's bookkeeping around every step). The same calls in the same
order, so the bodies move exactly as through pymunk's API (`tests/unit/test_physics.py`).

Where `make` has built `_steering.so` (from `steering.c`), a whole run of steps is one C call:
the loop over steps and robots was still half of a distributed world's Python at 32 robots
(docs/benchmarks.md), and chipmunk's steps then run without the GIL, so the process's receive
threads need not wait for them. Without it, the same loop in Python moves the bodies alike.

The same library reads every robot's pose after the steps in one call, rounded there for the
log and the dashboards as Python's round() rounds them (world/poses.py).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import cffi
import pymunk
from pymunk._chipmunk import ffi as chipmunk_ffi
from pymunk._chipmunk import lib

log = logging.getLogger("talkbots.world")

#: A driven robot: its body, its control body, and its forward speed (m/s).
Driven = tuple[pymunk.Body, pymunk.Body, float]
#: Steps of an interval: advance(steps, dt).
Advance = Callable[[int, float], None]
#: Every body's pose now, as read and rounded: read() -> (x, y, angle, ...), (the same rounded).
ReadPoses = Callable[[], tuple[list[float], list[float]]]

NATIVE_LIBRARY = Path(__file__).with_name("_steering.so")
#: Its declarations, which steering.c includes: cffi reads the same text.
NATIVE_DECLARATIONS = Path(__file__).with_name("steering.h")


class NativeSteps:
    """steering.c's loop, handed chipmunk's functions from pymunk's library."""

    def __init__(self, path: Path) -> None:
        if chipmunk_ffi.sizeof("cpVect") != 16:
            raise OSError("chipmunk's cpVect is not two doubles")
        self.ffi = ffi = cffi.FFI()
        ffi.cdef(NATIVE_DECLARATIONS.read_text(encoding="utf-8"))
        self.library = ffi.dlopen(str(path))
        self.run = self.library.talkbots_steer_and_step
        self.step = self._function("cpSpaceStep", "step_fn")
        self.rotation_of = self._function("cpBodyGetRotation", "rotation_fn")
        self.set_velocity = self._function("cpBodySetVelocity", "velocity_fn")
        self.read_poses = self.library.talkbots_read_poses
        self.round_decimals = self.library.talkbots_round_decimals
        self.position_of = self._function("cpBodyGetPosition", "position_fn")
        self.angle_of = self._function("cpBodyGetAngle", "angle_fn")

    def _function(self, name: str, kind: str) -> Any:
        return self.ffi.cast(kind, chipmunk_ffi.addressof(lib, name))

    def advance(self, space: pymunk.Space, driven: list[Driven]) -> Advance:
        # pymunk's pointers go in as they are (a `void *` takes any); cffi refuses an empty
        # array: one unused cell when nobody drives.
        new = self.ffi.new
        bodies = new("void *[]", [body._body for body, _, _ in driven] or 1)
        controls = new("void *[]", [control._body for _, control, _ in driven] or 1)
        forward = new("double[]", [speed for _, _, speed in driven] or 1)
        run, cp_space = self.run, space._space
        chipmunk = (self.step, self.rotation_of, self.set_velocity)
        cells = (bodies, controls, forward, len(driven))

        def advance(steps: int, dt: float) -> None:
            run(cp_space, *chipmunk, *cells, steps, dt)

        return advance

    def pose_reader(self, bodies: list[pymunk.Body], decimals: int) -> ReadPoses:
        """Every body's pose in one C call, and rounded as round(value, decimals) rounds it."""
        cells = 3 * len(bodies)
        new = self.ffi.new
        pointers = new("void *[]", [body._body for body in bodies] or 1)
        poses, rounded = new("double[]", cells or 1), new("double[]", cells or 1)
        read, unpack = self.read_poses, self.ffi.unpack
        getters = (self.position_of, self.angle_of)

        def read_poses() -> tuple[list[float], list[float]]:
            read(*getters, pointers, len(bodies), decimals, poses, rounded)
            return unpack(poses, cells), unpack(rounded, cells)

        return read_poses


def load_native_steps(path: Path = NATIVE_LIBRARY) -> NativeSteps | None:
    if not path.exists():
        log.info("%s is not built (make builds it): the arena steps in Python", path.name)
        return None
    try:
        return NativeSteps(path)
    except (OSError, AttributeError, cffi.CDefError) as error:
        log.warning("%s cannot be used (%s): the arena steps in Python", path.name, error)
        return None


#: None where the library is not built: the arena steps in Python.
native_steps = load_native_steps()


def python_steps(space: pymunk.Space, driven: list[Driven]) -> Advance:
    cells = [(body._body, control._body, forward) for body, control, forward in driven]
    rotation_of, set_velocity = lib.cpBodyGetRotation, lib.cpBodySetVelocity
    cp_space, step = space._space, lib.cpSpaceStep

    def advance(steps: int, dt: float) -> None:
        for _ in range(steps):
            for body, control, forward in cells:
                rotation = rotation_of(body)
                set_velocity(control, (rotation.x * forward, rotation.y * forward))
            step(cp_space, dt)

    return advance


@contextmanager
def stepping(space: pymunk.Space, driven: list[Driven]) -> Iterator[Advance]:
    """The steps of one interval, each after every driven robot is kept on its heading, its
    control body's velocity set to its forward speed along the body's heading. What pymunk's
    `Space.step` does around a step is done once for the interval: bodies added since the last
    step are checked by one step of pymunk's, the space is locked (a callback that adds or
    removes something has it deferred, as pymunk defers it), and nothing may be left deferred
    at the end: the arena's callbacks only read."""
    if space._bodies_to_check:
        space.step(0.0)  # pymunk's checks of the bodies added; chipmunk skips a step of 0
    steps = native_steps.advance if native_steps is not None else python_steps
    space._locked = True
    try:
        yield steps(space, driven)
    finally:
        space._locked = False
    if space._add_later or space._remove_later or space._post_step_callbacks:
        raise RuntimeError("a physics callback changed the space during an interval")
