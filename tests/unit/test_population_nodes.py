"""An arena and its robots on the in-memory bus: the in-process population's games."""

import io
import json

from agents.population_node import PopulationRobotNode
from bus import keys
from bus.fake import FakeBus, FakeNetwork
from schemas.population import PopulationSettings
from schemas.population_messages import PopulationAction
from world.arena_node import ArenaNode
from world.engines.population import play_population, replayed

RUN = "pop-test"


def one_arena(settings):
    network = FakeNetwork()
    log = io.StringIO()
    arena = ArenaNode(FakeBus(network), settings, run=RUN, arena=0, log_file=log)
    arena.connect()
    robots = [
        PopulationRobotNode(FakeBus(network), settings, run=RUN, index=i, instance=f"i{i}")
        for i in range(settings.robots)
    ]
    for robot in robots:
        robot.connect()
    return network, arena, robots, log


def test_an_arena_and_its_robots_play_the_in_process_population():
    settings = PopulationSettings(robots=6, rounds=40, seed=2)
    _, arena, robots, log = one_arena(settings)
    assert arena.wait_for_everyone(timeout_secs=1.0)
    arena.play()
    lines = [[json.loads(line)] for line in log.getvalue().splitlines()]
    replay = replayed(settings, lines)
    expected = play_population(settings)
    assert [r.as_json() for r in replay.records] == [r.as_json() for r in expected.records]
    assert all(robot.stopped.is_set() for robot in robots)
    tables = arena.collect_tables(timeout_secs=1.0)
    assert sorted(tables) == list(range(6))
    assert arena.counters == {}


def test_an_arena_counts_and_drops_actions_it_did_not_ask_for():
    settings = PopulationSettings(robots=4, rounds=3, seed=1)
    network, arena, _, _ = one_arena(settings)
    stray = PopulationAction(run=RUN, round=7, arena=0, robot=1, action=0)
    elsewhere = PopulationAction(run=RUN, round=1, arena=3, robot=1, action=0)
    for message in (stray, elsewhere):
        network.deliver(keys.arena(RUN, 0, "action/1"), message.model_dump_json().encode())
    network.deliver(keys.arena(RUN, 0, "action/1"), b'{"kind": "population_action"}')
    assert arena.counters == {"unexpected_action": 1, "foreign_action": 1}
    assert arena.bus.counters.rejected["population_action"] == 1


def test_a_hearer_acts_only_on_its_own_speakers_word():
    from schemas.population_messages import PopulationHistory, PopulationRadio, PopulationTurn

    settings = PopulationSettings(robots=4, rounds=3, seed=1)
    network = FakeNetwork()
    hearer = PopulationRobotNode(FakeBus(network), settings, run=RUN, index=1, instance="i1")
    hearer.connect()
    acted = []
    watcher = FakeBus(network)
    watcher.subscribe(keys.arena(RUN, 0, "action/*"), PopulationAction, acted.append)

    def put(key, message):
        network.deliver(key, message.model_dump_json().encode())

    put(keys.member(RUN, 1, "turn"), PopulationTurn(run=RUN, round=1, arena=0, robot=1, speaker=2))
    put(
        keys.member(RUN, 1, "history"),
        PopulationHistory(run=RUN, robot=1, arena=0, before=1, games=()),
    )
    put(keys.member(RUN, 1, "radio"), PopulationRadio(run=RUN, round=1, speaker=3, word=1))
    assert acted == []  # a word from a robot that is not its speaker
    put(keys.member(RUN, 1, "radio"), PopulationRadio(run=RUN, round=1, speaker=2, word=0))
    assert [(a.robot, a.round) for a in acted] == [(1, 1)]
    network.deliver(keys.member(RUN, 1, "turn"), b"not json")
    assert hearer.bus.counters.rejected["population_turn"] == 1
