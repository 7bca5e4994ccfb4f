"""A robot's iterations in order take a few steps (agents/roles.py: the roles'
`_turn_in_order`, a follower's `_radio_in_order`); the node's general steps take everything
else. Both must make the same decisions, learn the same tables and count the same air,
whatever order a follower's turn and radio come in."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.clock import ManualClock
from agents.roles import FollowerNode, LeaderNode, robot_node
from bus import keys
from bus.fake import FakeBus, FakeNetwork
from schemas.learner_settings import LearnerSettings
from schemas.messages import Action, RadioFrame, Turn
from schemas.processes import RobotOptions
from schemas.radio import RadioFaults, RadioSettings
from schemas.settings import GameSettings

RUN = "in-order"
#: A 2-word game's transmissions: each word whole, silence, both values (garbled), a value
#: outside the vocabulary, a word duplicated.
TRANSMISSIONS = [(0,), (1,), (), (0, 1), (5,), (1, 1)]

#: One iteration as it comes: (the radio before the turn?, its transmission, the
#: reinforcement the next turn carries, the radio said twice?).
iterations = st.lists(
    st.tuples(
        st.booleans(), st.sampled_from(TRANSMISSIONS), st.sampled_from([0, 1]), st.booleans()
    ),
    min_size=1,
    max_size=25,
)


def started(robot_id: str, game: GameSettings, network: FakeNetwork) -> LeaderNode | FollowerNode:
    """The leader (l1) or follower f1 (f1-1) of a 2-robot game, connected and started."""
    role = "leader" if robot_id == "leader" else "follower"
    options = RobotOptions(robot_id=robot_id, role=role, run=RUN)
    instance = "l1" if role == "leader" else "f1-1"
    node = robot_node(FakeBus(network), options, instance=instance, clock=ManualClock())
    node.connect()
    node._start(game, {"leader": "l1", "f1": "f1-1"})
    return node


def started_follower(game: GameSettings, *, in_order: bool) -> tuple[FollowerNode, list[Action]]:
    network = FakeNetwork()
    follower = started("f1", game, network)
    assert isinstance(follower, FollowerNode) and follower.in_order_path
    follower.in_order_path = in_order
    actions: list[Action] = []
    FakeBus(network).subscribe(keys.action(RUN, "f1"), Action, actions.append)
    return follower, actions


def played(
    game: GameSettings, plays: list[tuple[bool, tuple[int, ...], int, bool]], *, in_order: bool
):
    follower, actions = started_follower(game, in_order=in_order)
    before = None
    for iteration, (radio_first, packets, reinforcement, twice) in enumerate(plays, start=1):
        radio = RadioFrame(
            run=RUN, iteration=iteration, sender="leader", instance="l1", packets=packets
        )
        turn = Turn(run=RUN, iteration=iteration, robot="f1", reinforcement_before=before)
        messages = [radio, turn] if radio_first else [turn, radio]
        for message in [*messages, radio] if twice else messages:
            (follower.on_radio if isinstance(message, RadioFrame) else follower.on_turn)(message)
        before = reinforcement
    table = follower.brain.tables[0]
    return (
        [(a.iteration, a.action, a.heard) for a in actions],
        table.successes.tolist(),
        table.tries.tolist(),
        follower.link.stats.as_dict(),
        dict(follower.counters),
        follower.learned_through,
    )


@settings(max_examples=40, deadline=None)
@given(iterations, st.sampled_from(["ie", "ie-stay", "ucb1"]), st.booleans())
def test_the_in_order_steps_decide_and_learn_as_the_general_ones(plays, learner, faulty):
    radio = RadioSettings(default=RadioFaults(drop=0.3, duplicate=0.2) if faulty else RadioFaults())
    game = GameSettings(
        robots=2, words=2, seed=3, iterations=50, learner=LearnerSettings(name=learner), radio=radio
    )
    assert played(game, plays, in_order=True) == played(game, plays, in_order=False)


def test_the_in_order_steps_take_a_game_played_in_order():
    game = GameSettings(robots=2, words=2, seed=3, iterations=50)
    follower, actions = started_follower(game, in_order=True)
    calls = {"turn": 0, "radio": 0}
    general_turn, general_radio = FollowerNode._take_turn, FollowerNode._decide

    def counted(name, method):
        def call(*args, **kwargs):
            calls[name] += 1
            return method(*args, **kwargs)

        return call

    follower._take_turn = counted("turn", general_turn.__get__(follower))
    follower._decide = counted("radio", general_radio.__get__(follower))
    for iteration in range(1, 11):
        before = None if iteration == 1 else 1
        follower.on_turn(
            Turn(run=RUN, iteration=iteration, robot="f1", reinforcement_before=before)
        )
        follower.on_radio(
            RadioFrame(run=RUN, iteration=iteration, sender="leader", instance="l1", packets=(1,))
        )
    assert [a.iteration for a in actions] == list(range(1, 11))
    # The first turn carries no reinforcement: the general steps take it, and nothing after it.
    assert calls == {"turn": 1, "radio": 1}
    assert follower.learned_through == 9 and follower.counters["updates"] == 9


def test_contexts_and_utterances_take_the_general_steps():
    for game in (
        GameSettings(robots=2, scenario="context-words", context=True, seed=1),
        GameSettings(robots=2, scenario="compositional", seed=1),
    ):
        follower = started("f1", game, FakeNetwork())
        assert isinstance(follower, FollowerNode)
        assert follower.brain is not None and not follower.in_order_path


#: A leader's iteration as it comes: its cue (3 is none of the game's) and the reinforcement
#: the next turn carries.
leader_iterations = st.lists(
    st.tuples(st.sampled_from([0, 1, 1, 0, 3]), st.sampled_from([0, 1])), min_size=1, max_size=25
)


def leader_played(game: GameSettings, plays: list[tuple[int, int]], *, in_order: bool):
    network = FakeNetwork()
    leader = started("leader", game, network)
    assert isinstance(leader, LeaderNode)
    leader.in_order_path = in_order
    said: list[tuple[str, int, int | None, tuple[int, ...]]] = []
    listener = FakeBus(network)
    listener.subscribe(
        keys.action(RUN, "leader"),
        Action,
        lambda a: said.append(("action", a.iteration, a.action, (a.word or 0,))),
    )
    listener.subscribe(
        keys.radio_tx(RUN, "leader"),
        RadioFrame,
        lambda r: said.append(("radio", r.iteration, None, r.packets)),
    )
    before = None
    for iteration, (cue, reinforcement) in enumerate(plays, start=1):
        leader.on_turn(
            Turn(run=RUN, iteration=iteration, robot="leader", cue=cue, reinforcement_before=before)
        )
        before = reinforcement
    tables = [(t.successes.tolist(), t.tries.tolist()) for t in leader.brain.tables]
    return said, tables, dict(leader.counters), leader.learned_through


@settings(max_examples=40, deadline=None)
@given(leader_iterations, st.sampled_from(["ie", "ie-stay", "ucb1"]), st.booleans())
def test_a_leaders_in_order_steps_speak_and_learn_as_the_general_ones(plays, learner, bound):
    game = GameSettings(
        robots=2,
        words=2,
        seed=5,
        iterations=50,
        learner=LearnerSettings(name=learner),
        leader="bound" if bound else "pair",
    )
    assert leader_played(game, plays, in_order=True) == leader_played(game, plays, in_order=False)
