"""A population robot's callbacks in one process, warm and with the caches cold, for
`talkbots bench`.

In a distributed run every robot process wakes for a message after the 30-odd others on the
two cores have run, and finds its code and data evicted from the caches. This replays the
messages one robot of a population received (recorded on the in-memory bus) into a fresh
robot, once back to back and once writing a buffer larger than the caches before each message,
and times its callbacks (decoding included, sends serialized and dropped). The cold figure comes
close to what a distributed robot's callbacks cost (docs/benchmarks.md, "A robot's callbacks,
cold, in one process"); the warm one is what the same work costs hot.
"""

from __future__ import annotations

import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.population_node import PopulationRobotNode
from bus import keys
from bus.fake import FakeBus, FakeNetwork, key_matches
from schemas.population import PopulationSettings
from world.arena_node import ArenaNode

RUN = "cold-callbacks"
#: Written before each message of the cold replay: more than this machine's L3 (32 MiB).
FLUSH_MIB = 64
ROBOT = 3


@dataclass
class RecordingNetwork(FakeNetwork):
    """The in-memory bus, keeping what one robot's subscriptions receive."""

    robot: int = ROBOT
    received: list[tuple[str, bytes]] = field(default_factory=list)

    def deliver(self, key: str, payload: bytes) -> None:
        if key.startswith(keys.member(RUN, self.robot, "")) or key.endswith("/end"):
            self.received.append((key, payload))
        super().deliver(key, payload)


def received_by_one_robot(settings: PopulationSettings) -> list[tuple[str, bytes]]:
    """Every message robot ROBOT received in a one-arena population on the in-memory bus."""
    network = RecordingNetwork()
    arena = ArenaNode(FakeBus(network), settings, run=RUN, arena=0, log_file=io.StringIO())
    arena.connect()
    robots = [
        PopulationRobotNode(FakeBus(network), settings, run=RUN, index=i, instance=f"i{i}")
        for i in range(settings.robots)
    ]
    for robot in robots:
        robot.connect()
    if not arena.wait_for_everyone(timeout_secs=5.0):
        raise RuntimeError("cold callbacks: the in-memory population did not assemble")
    arena.play()
    return network.received


@dataclass
class ReplayNetwork(FakeNetwork):
    """The in-memory bus with each key's subscriptions looked up once (the replayed robot
    declares all of them before its first message), so that the replay times the robot and
    not the lookup. What the robot sends is serialized and goes to nobody."""

    matched: dict[str, list[Callable[[str, bytes], None]]] = field(default_factory=dict)

    def callbacks(self, key: str) -> list[Callable[[str, bytes], None]]:
        found = self.matched.get(key)
        if found is None:
            found = self.matched[key] = [c for e, c in self.subscriptions if key_matches(e, key)]
        return found

    def deliver(self, key: str, payload: bytes) -> None:
        for callback in self.callbacks(key):
            callback(key, payload)


def replay(
    settings: PopulationSettings, inbox: list[tuple[str, bytes]], flush: np.ndarray | None
) -> tuple[float, int]:
    """Microseconds of all the robot's callbacks, and the games it played."""
    network = ReplayNetwork()
    bus = FakeBus(network)
    PopulationRobotNode(bus, settings, run=RUN, index=ROBOT, instance="replayed").connect()
    # What it sent itself (its recover asks, its table) was recorded too: nobody hears it.
    heard = [(key, payload) for key, payload in inbox if network.callbacks(key)]
    took = 0
    for key, payload in heard:
        if flush is not None:
            np.add(flush, 1, out=flush)
        started = time.perf_counter_ns()
        network.deliver(key, payload)
        took += time.perf_counter_ns() - started
    return took / 1000, bus.counters.sent["population_action"]


def callback_costs(*, rounds: int = 600) -> dict[str, Any]:
    """A robot's callbacks, in microseconds per game it played, warm and cold. Whichever
    message makes it act (its turn, or the word after it), a game's work is the same."""
    settings = PopulationSettings(robots=8, arenas=1, rounds=rounds, seed=2)
    inbox = received_by_one_robot(settings)
    flush = np.zeros(FLUSH_MIB << 20, dtype=np.uint8)
    figures: dict[str, Any] = {"rounds": rounds, "messages": len(inbox), "flush_mib": FLUSH_MIB}
    for name, buffer in (("warm", None), ("cold", flush)):
        took, games = replay(settings, inbox, buffer)
        figures["games"] = games
        figures[f"{name}_us_per_game"] = took / games
    figures["cold_over_warm"] = figures["cold_us_per_game"] / figures["warm_us_per_game"]
    return figures
