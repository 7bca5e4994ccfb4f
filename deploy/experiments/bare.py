"""The bare zenoh runs `talkbots bench` measures talkbots against: the chain of one troupe
iteration (bus/bare_chain.py) and a population's pair games (bus/bare_population.py), each
with talkbots' zenoh configuration, as peers or clients of a router like the real thing."""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

from deploy import launch
from deploy.launch.children import child_command
from schemas.processes import RouterOptions
from schemas.transport import TransportSettings


def bare_chain(
    *, robots: int, iterations: int, through_router: bool = False, pace_hz: float | None = None
) -> dict[str, float]:
    """The bare zenoh chain: one world and `robots` robot processes of bus/bare_chain.py, as
    peers or (through_router) all clients of a router, as a talkbots troupe would be; pace_hz:
    held to at most that many iterations a second."""
    port = launch.free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    command = [sys.executable, "-m", "bus.bare_chain"]
    helpers: list[subprocess.Popen[Any]] = []
    if through_router:
        router = RouterOptions(transport=TransportSettings(listen=(endpoint,)))
        helpers.append(
            subprocess.Popen(
                child_command(router, log_level="WARNING"),
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        launch.wait_for_listener(port)
    mode = ["--through-router"] if through_router else []
    pace = ["--pace", str(pace_hz)] if pace_hz else []
    world = subprocess.Popen(
        [
            *command,
            "world",
            "--endpoint",
            endpoint,
            "--robots",
            str(robots),
            "--iterations",
            str(iterations),
            *mode,
            *pace,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert world.stdout is not None
    world.stdout.readline()  # subscribed: the robots may come
    children = [
        subprocess.Popen(
            [*command, "robot", "--endpoint", endpoint, "--index", str(i), *mode],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        for i in range(robots)
    ]
    try:
        out, err = world.communicate(timeout=600)
        if world.returncode != 0:
            raise RuntimeError(f"bare chain failed: {err.strip().splitlines()[-1:]}")
        figures: dict[str, float] = json.loads(out.strip().splitlines()[-1])
        robot_cpu = []
        for child in children:
            printed = child.communicate(timeout=30)[0].strip().splitlines()
            if printed:
                robot_cpu.append(json.loads(printed[-1])["cpu_seconds"])
        if robot_cpu:
            mean = sum(robot_cpu) / len(robot_cpu)
            figures["robot_cpu_us_per_iteration_mean"] = 1e6 * mean / iterations
        return figures
    finally:
        for child in [world, *children]:
            _end(child)
        for helper in helpers:
            _end(helper, asked=True)


def bare_population(*, robots: int, arenas: int, rounds: int) -> dict[str, float]:
    """The bare zenoh population: a router, `arenas` arena and `robots` robot processes of
    bus/bare_population.py, every one a client of the router, as a population's are."""
    port = launch.free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = RouterOptions(transport=TransportSettings(listen=(endpoint,)))
    helper = subprocess.Popen(
        child_command(router, log_level="WARNING"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    command = [sys.executable, "-m", "bus.bare_population"]
    shape = ["--endpoint", endpoint, "--robots", str(robots), "--arenas", str(arenas)]
    children: list[subprocess.Popen[Any]] = []
    try:
        launch.wait_for_listener(port)
        arena_processes = []
        for arena in range(arenas):
            process = subprocess.Popen(
                [*command, "arena", *shape, "--index", str(arena), "--rounds", str(rounds)],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            assert process.stdout is not None
            process.stdout.readline()  # subscribed: the robots may come
            arena_processes.append(process)
        children += arena_processes
        children += [
            subprocess.Popen(
                [*command, "robot", *shape, "--index", str(i)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            for i in range(robots)
        ]
        played = []
        for process in arena_processes:
            out, err = process.communicate(timeout=600)
            if process.returncode != 0:
                raise RuntimeError(f"bare population failed: {err.strip().splitlines()[-1:]}")
            played.append(json.loads(out.strip().splitlines()[-1]))
        games = sum(arena["games"] for arena in played)
        return {
            "game_iterations_per_second": games / max(arena["wall_seconds"] for arena in played),
            "arena_cpu_us_per_game": sum(a["arena_cpu_us_per_game"] for a in played) / arenas,
        }
    finally:
        for child in children:
            _end(child)
        _end(helper, asked=True)


def _end(process: subprocess.Popen[Any], *, asked: bool = False) -> None:
    """End a process of the bare chain: it ends by itself (or, asked, on SIGTERM) within 10 s,
    or is killed (a zenoh session can take 11-13 s to close)."""
    if asked:
        process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
