"""What the world puts on the bus each iteration, and what goes to dashboards only."""

import json

from bus import keys
from bus.fake import FakeBus, FakeNetwork
from schemas.messages import TableSnapshot
from schemas.settings import GameSettings
from tests.unit.test_nodes_on_fake_bus import RUN, build, played
from world.engines.scalar import play


class TurnSpy(FakeNetwork):
    """A fake network that keeps every turn put on it, by key."""

    def __init__(self) -> None:
        super().__init__()
        self.turns: list[tuple[str, dict]] = []

    def deliver(self, key: str, payload: bytes) -> None:
        if key.endswith("/turn"):
            self.turns.append((key, json.loads(payload)))
        super().deliver(key, payload)


def test_without_readings_the_followers_turns_are_one_message():
    network = TurnSpy()
    played(GameSettings(robots=3, words=2, seed=2, iterations=5), network)
    keys_of_turns = [key for key, _ in network.turns]
    assert keys_of_turns == [keys.turn(RUN, "leader"), keys.followers_turn(RUN)] * 5
    shared = [turn for key, turn in network.turns if key == keys.followers_turn(RUN)]
    assert all(turn["robot"] is None and turn["sensors"] is None for turn in shared)
    assert all(turn["cue"] is None for turn in shared)


def test_with_readings_every_robot_gets_its_own_turn():
    settings = GameSettings(robots=3, seed=2, iterations=5, scenario="context-words")
    network = TurnSpy()
    world, _ = build(settings, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    outcome = world.play()
    assert outcome.completed
    assert {key for key, _ in network.turns} == {keys.turn(RUN, r) for r in ("leader", "f1", "f2")}
    assert all(turn["sensors"] is not None for _, turn in network.turns)
    assert [r.as_json() for r in outcome.records] == [r.as_json() for r in play(settings).records]


def periodic_tables(dashboard: bool) -> tuple[list[str], int]:
    """The periodic tables a dashboard gets in a 40-iteration game (if one listens), and how
    many tables the world took before its final ones."""
    network = FakeNetwork()
    seen: list[str] = []
    if dashboard:
        live = keys.live(keys.table(RUN, keys.ANY))
        FakeBus(network).subscribe(live, TableSnapshot, lambda table: seen.append(table.robot))
    world, _ = build(GameSettings(robots=2, words=2, seed=1, iterations=40), network)
    taken: list[bool] = []
    world.finals.take_table = lambda table: taken.append(table.final)  # type: ignore[method-assign]
    assert world.wait_for_troupe(timeout_secs=1.0)
    world.play()
    return seen, taken.count(False)


def test_periodic_tables_go_to_dashboards_only_and_only_while_one_listens():
    seen, periodic_taken_by_world = periodic_tables(dashboard=True)
    # snapshot_every 10 on a manual clock that never moves: each robot's first is due.
    assert sorted(seen) == ["f1", "leader"]
    assert periodic_taken_by_world == 0
    assert periodic_tables(dashboard=False) == ([], 0)
