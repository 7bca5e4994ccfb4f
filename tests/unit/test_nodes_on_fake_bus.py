"""Robot and world nodes on the in-memory bus: the whole protocol, no network."""

import json
from pathlib import Path

import pytest

from agents.clock import ManualClock
from agents.keeping import RobotCheckpoints
from agents.roles import robot_node
from bus import keys
from bus.fake import FakeBus, FakeNetwork
from schemas.messages import (
    Action,
    RadioFrame,
    Reinforcement,
    RunControl,
    Status,
    Turn,
)
from schemas.names import robot_ids
from schemas.processes import RobotOptions, WorldOptions
from schemas.settings import GameSettings
from world.engines.scalar import play
from world.node import WorldNode

RUN = "test-run"
#: Every key the world and the robots of a 2-robot game listen on.
LISTENED = [
    keys.turn(RUN, "leader"),
    keys.turn(RUN, "f1"),
    keys.followers_turn(RUN),
    keys.reinforcement(RUN),
    keys.control(RUN),
    keys.action(RUN, "leader"),
    keys.action(RUN, "f1"),
    keys.radio_tx(RUN, "leader"),
    keys.status(RUN, "f1"),
    keys.table(RUN, "f1"),
    keys.radio_stats(RUN, "f1"),
]


def robot(network: FakeNetwork, robot_id: str, instance: str, *, clock=None, **options):
    """A robot node on the fake network, on a clock of its own unless given one."""
    role = "leader" if robot_id == "leader" else "follower"
    robot_options = RobotOptions(robot_id=robot_id, role=role, run=RUN, **options)
    return robot_node(
        FakeBus(network), robot_options, instance=instance, clock=clock or ManualClock()
    )


def build(settings: GameSettings, network: FakeNetwork, **world_options):
    """A world and its robots on one fake network, on one manual clock: timeouts pass at once."""
    clock = ManualClock()
    robots = []
    for robot_id in robot_ids(settings.robots):
        node = robot(network, robot_id, f"{robot_id}-1", clock=clock)
        node.connect()
        robots.append(node)
    log_file = world_options.pop("log_file", None)
    options = WorldOptions(
        run=RUN,
        settings_path=Path("settings.json"),
        action_timeout_secs=world_options.pop("action_timeout_secs", 1.0),
        **world_options,
    )
    world = WorldNode(
        bus=FakeBus(network),
        settings=settings,
        run=RUN,
        instance="w1",
        options=options,
        log_file=log_file,
        final_wait_secs=0.1,
        clock=clock,
    )
    world.connect()
    return world, robots


@pytest.mark.parametrize("robots", [2, 3, 5])
def test_a_troupe_on_the_fake_bus_makes_the_in_process_choices(robots):
    settings = GameSettings(robots=robots, words=3, seed=5, iterations=60)
    network = FakeNetwork()
    world, nodes = build(settings, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    outcome = world.play()
    assert outcome.completed
    assert [r.as_json() for r in outcome.records] == [r.as_json() for r in play(settings).records]
    assert all(node.stopped.is_set() for node in nodes)
    assert world.lexicon() is not None
    assert world.counters == {}


def played(settings: GameSettings, network: FakeNetwork):
    """A world and its robots on the network, after a game played to its end."""
    world, nodes = build(settings, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    assert world.play().completed
    return world, nodes


def test_the_world_logs_every_iteration(tmp_path):
    settings = GameSettings(robots=2, words=2, seed=1, iterations=10)
    path = tmp_path / "log.jsonl"
    with path.open("w") as log_file:
        world, _ = build(settings, FakeNetwork(), log_file=log_file)
        assert world.wait_for_troupe(timeout_secs=1.0)
        world.play()
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert [line["iteration"] for line in lines] == list(range(1, 11))
    assert set(lines[0]) >= {
        "cue",
        "leader_action",
        "word",
        "follower_actions",
        "reinforcement",
        "missing",
        "poses",
    }


def test_a_missing_robot_counts_as_wrong_and_is_reported():
    settings = GameSettings(robots=3, words=2, seed=1, iterations=3)
    network = FakeNetwork()
    world, nodes = build(settings, network, action_timeout_secs=0.05, absent="go-on")
    assert world.wait_for_troupe(timeout_secs=1.0)
    nodes[2].bus.close()  # f2 drops off the bus
    outcome = world.play()
    assert all(r.reinforcement == 0 for r in outcome.records)
    assert world.counters["missing_action"] == 3
    assert world.paused_secs == 0


def test_with_pause_the_world_waits_for_a_gone_robot_before_going_on_without_it():
    settings = GameSettings(robots=3, words=2, seed=1, iterations=3)
    network = FakeNetwork()
    world, nodes = build(settings, network, absent="pause", absent_timeout_secs=0.2)
    assert world.wait_for_troupe(timeout_secs=1.0)
    nodes[2].bus.close()  # f2 drops off the bus and never comes back
    outcome = world.play()
    assert outcome.completed
    assert world.counters["missing_action"] == 3
    assert world.paused_secs >= 3 * 0.2


def test_bad_input_is_counted_and_dropped_and_the_run_goes_on():
    settings = GameSettings(robots=2, words=2, seed=3, iterations=20)
    network = FakeNetwork()
    world, nodes = build(settings, network)
    # A second robot claiming to be f1, appearing before the start.
    impostor = robot(network, "f1", "f1-2")
    impostor.connect()
    assert world.wait_for_troupe(timeout_secs=1.0)
    assert world.counters["duplicate_robot_id"] >= 1
    stranger = FakeBus(network)
    # Malformed payloads on every key the robots and world listen to.
    for key in LISTENED:
        network.raw_put(key, b"{not json")
        network.raw_put(key, b'{"kind": "turn", "extra": 1}')
    # A message for another run, an unknown robot and an action for a past iteration.
    stranger.sender(keys.turn(RUN, "leader"))(
        Turn(run="other-run", iteration=1, robot="leader", cue=0)
    )
    stranger.sender(keys.action(RUN, "f9"))(
        Action(run=RUN, iteration=1, robot="f9", instance="x", action=0)
    )
    outcome = world.play()
    stranger.sender(keys.action(RUN, "f1"))(
        Action(run=RUN, iteration=1, robot="f1", instance="f1-1", action=0)
    )
    assert outcome.completed
    assert [r.as_json() for r in outcome.records] == [r.as_json() for r in play(settings).records]
    assert world.counters["unknown_robot"] >= 1
    assert world.counters["stale_action"] == 1
    assert nodes[0].counters["wrong_run"] == 1
    assert sum(world.bus.counters.rejected.values()) >= 4
    assert sum(nodes[1].bus.counters.rejected.values()) >= 4


def test_a_follower_ignores_radio_from_an_impostor_leader():
    settings = GameSettings(robots=2, words=2, seed=3, iterations=5)
    network = FakeNetwork()
    world, nodes = build(settings, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    FakeBus(network).sender(keys.radio_tx(RUN, "leader"))(
        RadioFrame(run=RUN, iteration=1, sender="leader", instance="evil", packets=(1,))
    )
    assert nodes[1].counters["radio_from_impostor"] == 1
    assert world.play().completed


def lone_follower(network: FakeNetwork, *, leader_present: bool = False):
    """A started follower f1 of a 2-robot game, and the actions it publishes."""
    follower = robot(network, "f1", "f1-1")
    follower.connect()
    if leader_present:
        FakeBus(network).declare_presence(keys.alive(RUN, "leader") + "/l1")
    settings = GameSettings(robots=2, words=2, seed=3, iterations=5)
    follower._start(settings, {"leader": "l1", "f1": "f1-1"})
    actions: list[Action] = []
    FakeBus(network).subscribe(keys.action(RUN, "f1"), Action, actions.append)
    return follower, actions


def test_a_follower_waits_for_the_last_reinforcement_before_deciding():
    network = FakeNetwork()
    _follower, actions = lone_follower(network)
    leader_radio = FakeBus(network).sender(keys.radio_tx(RUN, "leader"))
    rewards = FakeBus(network).sender(keys.reinforcement(RUN))
    leader_radio(RadioFrame(run=RUN, iteration=1, sender="leader", instance="l1", packets=(0,)))
    leader_radio(RadioFrame(run=RUN, iteration=2, sender="leader", instance="l1", packets=(1,)))
    assert [a.iteration for a in actions] == [1]
    rewards(Reinforcement(run=RUN, iteration=1, reinforcement=0))
    assert [a.iteration for a in actions] == [1, 2]


def test_a_follower_learns_from_the_reinforcement_its_next_turn_carries():
    network = FakeNetwork()
    follower, actions = lone_follower(network)
    leader_radio = FakeBus(network).sender(keys.radio_tx(RUN, "leader"))
    turns = FakeBus(network).sender(keys.turn(RUN, "f1"))
    turns(Turn(run=RUN, iteration=1, robot="f1"))
    leader_radio(RadioFrame(run=RUN, iteration=1, sender="leader", instance="l1", packets=(0,)))
    leader_radio(RadioFrame(run=RUN, iteration=2, sender="leader", instance="l1", packets=(1,)))
    assert [a.iteration for a in actions] == [1]
    turns(Turn(run=RUN, iteration=2, robot="f1", reinforcement_before=1))
    assert [a.iteration for a in actions] == [1, 2]
    assert follower.learned_through == 1 and follower.counters["updates"] == 1
    assert follower.brain.tables[0].successes.sum() == 1
    # The same turn again (sent to a robot that came back): only the turn is stale.
    turns(Turn(run=RUN, iteration=2, robot="f1", reinforcement_before=1))
    assert follower.counters["updates"] == 1 and follower.counters["stale"] == 0


def test_a_follower_acts_on_silence_when_the_transmission_never_comes():
    network = FakeNetwork()
    follower, actions = lone_follower(network, leader_present=True)
    FakeBus(network).sender(keys.turn(RUN, "f1"))(Turn(run=RUN, iteration=1, robot="f1"))
    follower.expire_silent_transmissions(timeout_secs=60.0)
    assert actions == []
    follower.clock.advance(61.0)
    follower.expire_silent_transmissions(timeout_secs=60.0)
    assert [(a.iteration, a.heard) for a in actions] == [(1, None)]
    assert follower.counters["transmissions_missing"] == 1
    assert follower.link.stats.words_lost == 1
    assert follower.link.stats.packets_sent == follower.link.stats.packets_dropped == 1


def test_a_follower_that_acted_is_not_missing_its_transmission_while_it_waits_to_learn():
    network = FakeNetwork()
    follower, actions = lone_follower(network)
    FakeBus(network).sender(keys.turn(RUN, "f1"))(Turn(run=RUN, iteration=1, robot="f1"))
    FakeBus(network).sender(keys.radio_tx(RUN, "leader"))(
        RadioFrame(run=RUN, iteration=1, sender="leader", instance="l1", packets=(1,))
    )
    follower.clock.advance(61.0)  # the world is slow to reinforce, and no leader is present
    follower.expire_silent_transmissions(timeout_secs=60.0)
    assert [(a.iteration, a.heard) for a in actions] == [(1, 1)]
    assert follower.counters["transmissions_missing"] == 0
    assert follower.link.stats.words_heard == 1 and follower.link.stats.words_lost == 0


def test_a_robot_waits_for_a_world_that_left_and_forgets_its_absence_when_it_is_back():
    settings = GameSettings(robots=2, words=2, seed=3, iterations=5)
    network = FakeNetwork()
    world, (leader, _follower) = build(settings, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    world_token = keys.alive(RUN, "world") + "/w1"
    leader.on_presence(world_token, False)
    assert not leader.stopped.is_set()
    leader.clock.advance(1.0)
    assert leader.world_gone(grace_secs=0.0)
    assert not leader.world_gone(grace_secs=60.0)
    leader.on_presence(world_token, True)
    assert leader.presence.world_absent_since is None
    assert not leader.world_gone(grace_secs=0.0)


def test_a_follower_with_no_leader_present_acts_on_silence_at_once():
    network = FakeNetwork()
    follower, actions = lone_follower(network)
    FakeBus(network).sender(keys.turn(RUN, "f1"))(Turn(run=RUN, iteration=1, robot="f1"))
    follower.expire_silent_transmissions(timeout_secs=60.0)
    assert [(a.iteration, a.heard) for a in actions] == [(1, None)]


def test_a_restarted_robot_takes_up_its_checkpoint_and_the_iteration_in_play(tmp_path):
    settings = GameSettings(robots=2, words=2, seed=3, iterations=50)
    network = FakeNetwork()
    world, (leader, _follower) = build(settings, network)
    for node in (leader, _follower):
        node.checkpoints = RobotCheckpoints(
            tmp_path, node.robot_id, every=5, min_secs=0.0, clock=node.clock
        )
        node.reporter.checkpoints = node.checkpoints
    assert world.wait_for_troupe(timeout_secs=1.0)
    for iteration in range(1, 13):
        world.play_iteration(iteration)
    world.send_held()
    assert leader.checkpoints.flush(10.0)
    assert (tmp_path / "leader.npz").exists()
    reborn = robot(network, "leader", "leader-2", checkpoint_dir=tmp_path, checkpoint_every=5)
    reborn.connect()
    # Before the world's start, a reinforcement says nothing to a robot that has not started.
    FakeBus(network).sender(keys.reinforcement(RUN))(
        Reinforcement(run=RUN, iteration=12, reinforcement=0)
    )
    assert reborn.learned_through == 0 and reborn.counters["before_start"] == 1
    start = RunControl(
        run=RUN, command="start", settings=settings, roster={"leader": "leader-2"}, playing=14
    )
    reborn.on_control(start)
    assert reborn.counters["restored"] == 1
    assert reborn.learned_through == 13
    assert reborn.counters["missed_iterations"] == 3  # 11, 12, 13: after the checkpoint of 10
    saved = leader.brain.tables[0]
    restored = reborn.brain.tables[0]
    assert restored.tries.sum() == reborn.counters["updates"] == 10
    assert saved.tries.sum() == 12


def test_the_world_acknowledges_every_robots_final_messages_and_a_robot_can_say_them_again():
    settings = GameSettings(robots=3, words=2, seed=1, iterations=5)
    network = FakeNetwork()
    _, nodes = played(settings, network)
    assert all(node.acknowledged.is_set() for node in nodes)
    statuses = []
    FakeBus(network).subscribe(keys.status(RUN, "f1"), Status, statuses.append)
    nodes[1].resend_finals()
    assert [s.state for s in statuses] == ["stopping"]


def test_a_task_changed_mid_run_is_logged_judged_by_and_taken_up_by_a_resumed_world(tmp_path):
    from deploy.analysis.check import Audit, _reinforcements
    from schemas.runfiles import RunFolder
    from schemas.task import Task
    from world.model import WorldModel

    settings = GameSettings(robots=2, words=2, seed=1, iterations=12)
    swapped = Task(appropriate=((1, 1), (0, 0)))
    path = tmp_path / "log.jsonl"
    network = FakeNetwork()
    with path.open("w") as log_file:
        world, _ = build(settings, network, log_file=log_file)
        assert world.wait_for_troupe(timeout_secs=1.0)
        for iteration in range(1, 5):
            world.play_iteration(iteration)
        change = RunControl(run=RUN, command="change-task", task=swapped)
        FakeBus(network).sender(keys.control(RUN))(change)
        for iteration in range(5, 9):
            world.play_iteration(iteration)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert ["task_override" in line for line in lines] == [False] * 4 + [True] + [False] * 3
    entries = RunFolder(tmp_path).read_log()
    audit = Audit()
    _reinforcements(audit, settings, entries)
    assert audit.ok, audit.failed
    resumed = WorldModel(settings, ["leader", "f1"], physics=False)
    resumed.restore(entries)
    assert resumed.task_override == swapped


def test_a_second_instance_of_a_robot_waits_and_a_superseded_one_leaves():
    """The world's roster says which instance plays an id: a duplicate never starts, takes no
    acknowledgement as its own, and an instance that played and was replaced leaves."""
    settings = GameSettings(robots=2, words=2, seed=3, iterations=5)
    network = FakeNetwork()
    world, nodes = build(settings, network)
    duplicate = robot(network, "f1", "f1-2")
    duplicate.connect()
    assert world.wait_for_troupe(timeout_secs=1.0)
    assert world.play().completed
    assert duplicate.brain is None and duplicate.counters["not_accepted"] >= 1
    assert nodes[1].acknowledged.is_set() and not duplicate.acknowledged.is_set()
    played = nodes[1]
    replaced = RunControl(
        run=RUN,
        command="start",
        settings=settings,
        roster={"leader": "leader-1", "f1": "f1-2"},
        playing=6,
    )
    played.on_control(replaced)
    assert played.superseded.is_set()


def test_a_robot_the_roster_does_not_name_does_not_start():
    settings = GameSettings(robots=2, words=2, roster=("boss", "ann"))
    stranger = robot(FakeNetwork(), "f1", "f1-1")
    stranger._start(settings, {"boss": "b1", "ann": "a1"})
    assert stranger.brain is None and stranger.counters["not_in_roster"] == 1
    follower = robot(FakeNetwork(), "ann", "a1")
    follower._start(settings, {"boss": "b1", "ann": "a1"})
    assert follower.brain is not None and follower.index == 1
