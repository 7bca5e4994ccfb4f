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


def connected_robots(network, settings):
    robots = [
        PopulationRobotNode(FakeBus(network), settings, run=RUN, index=i, instance=f"i{i}")
        for i in range(settings.robots)
    ]
    for robot in robots:
        robot.connect()
    return robots


def one_arena(settings):
    network = FakeNetwork()
    log = io.StringIO()
    arena = ArenaNode(FakeBus(network), settings, run=RUN, arena=0, log_file=log)
    arena.connect()
    return network, arena, connected_robots(network, settings), log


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


def test_a_migrants_turn_waits_for_the_game_before_it_in_the_arena_it_left():
    from schemas.population_messages import (
        PopulationHistory,
        PopulationRadio,
        PopulationReinforcement,
        PopulationTurn,
    )

    settings = PopulationSettings(robots=4, arenas=2, rounds=3, seed=1)
    network = FakeNetwork()
    robot = PopulationRobotNode(FakeBus(network), settings, run=RUN, index=1, instance="i1")
    robot.connect()
    acted = []
    watcher = FakeBus(network)
    watcher.subscribe(keys.arena(RUN, keys.ANY, "action/*"), PopulationAction, acted.append)

    def put(key, message):
        network.deliver(key, message.model_dump_json().encode())

    # Arena 1 is ahead: the turn of round 3 comes first, naming round 2 as the game before.
    later = PopulationTurn(run=RUN, round=3, arena=1, robot=1, speaker=2, previous=2)
    put(keys.member(RUN, 1, "turn"), later)
    for arena in (0, 1):
        history = PopulationHistory(run=RUN, robot=1, arena=arena, before=3, games=())
        put(keys.member(RUN, 1, "history"), history)
    put(keys.member(RUN, 1, "radio"), PopulationRadio(run=RUN, round=3, speaker=2, word=0))
    assert acted == []
    earlier = PopulationTurn(run=RUN, round=2, arena=0, robot=1, cue=0, hearers=(3,))
    put(keys.member(RUN, 1, "turn"), earlier)
    assert [(a.arena, a.round) for a in acted] == [(0, 2)]
    reinforcement = PopulationReinforcement(run=RUN, round=2, robot=1, reinforcement=1)
    put(keys.member(RUN, 1, "reinforcement"), reinforcement)
    assert [(a.arena, a.round) for a in acted] == [(0, 2), (1, 3)]


def test_two_arenas_at_their_own_pace_play_the_in_process_population():
    import threading

    settings = PopulationSettings(robots=8, arenas=2, migration=0.3, rounds=60, seed=4)
    network = FakeNetwork()
    logs = [io.StringIO(), io.StringIO()]
    arenas = [
        ArenaNode(FakeBus(network), settings, run=RUN, arena=a, log_file=logs[a]) for a in (0, 1)
    ]
    for arena in arenas:
        arena.connect()
    robots = connected_robots(network, settings)
    # Arena 1 paced, arena 0 not: arena 0 runs ahead until a migrant from arena 1 holds it.
    players = [
        threading.Thread(target=arenas[0].play),
        threading.Thread(target=arenas[1].play, kwargs={"pace_hz": 400.0}),
    ]
    for player in players:
        player.start()
    for player in players:
        player.join(timeout=60)
    assert not any(player.is_alive() for player in players)
    lines = [[json.loads(line) for line in log.getvalue().splitlines()] for log in logs]
    replay = replayed(settings, [list(pair) for pair in zip(*lines, strict=True)])
    expected = play_population(settings)
    assert [r.as_json() for r in replay.records] == [r.as_json() for r in expected.records]
    # Each arena's bodies, migrants coming and going, where the in-process engine has them.
    logged_stages = [[line["poses"] for line in pair] for pair in zip(*lines, strict=True)]
    assert logged_stages == expected.stages
    assert all(robot.stopped.is_set() for robot in robots)
    assert all(arena.counters == {} for arena in arenas)


def test_an_arena_refuses_to_resume_from_another_populations_log():
    import pytest

    other = PopulationSettings(robots=6, arenas=1, rounds=5, seed=3)
    _, first, _, first_log = one_arena(other)
    first.play()
    lines = [json.loads(line) for line in first_log.getvalue().splitlines()[:2]]
    played = PopulationSettings(robots=6, arenas=2, migration=0.5, rounds=5, seed=2)
    resumed = ArenaNode(FakeBus(FakeNetwork()), played, run=RUN, arena=0, logged=lines)
    with pytest.raises(ValueError, match="round 1 is not this population's"):
        resumed.play()
