"""Every key the world and robots listen on, fed garbage: nothing crashes, everything is counted
as rejected, and the run's result does not change."""

import contextlib
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from bus import keys
from bus.fake import FakeNetwork, key_matches
from schemas.messages import Action, RadioFrame, Reinforcement, RunControl, Turn
from schemas.settings import GameSettings
from tests.unit.test_nodes_on_fake_bus import LISTENED, RUN, build
from world.engines.scalar import play

VALID = [
    Turn(run=RUN, iteration=1, robot="leader", cue=0, reinforcement_before=1),
    Reinforcement(run=RUN, iteration=1, reinforcement=1),
    RunControl(run=RUN, command="pause"),
    Action(run=RUN, iteration=1, robot="f1", instance="f1-1", action=0),
    RadioFrame(run=RUN, iteration=1, sender="leader", instance="leader-1", packets=(1,)),
]


def broken(message, how: str, data) -> bytes:
    """A payload that no longer validates: a wrong type, an extra key, cut short."""
    document = json.loads(message.model_dump_json())
    if how == "wrong-type":
        field = data.draw(st.sampled_from(sorted(document)))
        document[field] = data.draw(st.sampled_from([[1, 2], {"x": 1}, "?", 1.5, -1]))
        # Some replacements still validate (two radio packets instead of one): make sure.
        with contextlib.suppress(ValidationError):
            type(message).model_validate_json(json.dumps(document))
            document["extra"] = 1
        return json.dumps(document).encode()
    if how == "extra-key":
        document["surprise"] = data.draw(st.integers())
        return json.dumps(document).encode()
    text = message.model_dump_json()
    return text[: data.draw(st.integers(0, len(text) - 2))].encode()


payloads = st.one_of(
    st.binary(max_size=200),
    st.just(b"x" * 1_000_000),
    st.tuples(st.sampled_from(VALID), st.sampled_from(["wrong-type", "extra-key", "cut"])),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_garbage_on_every_key_is_rejected_and_changes_nothing(data):
    game = GameSettings(robots=2, words=2, seed=3, iterations=12)
    network = FakeNetwork()
    world, robots = build(game, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    sent = expected_rejections = 0
    for key in LISTENED:
        for _ in range(data.draw(st.integers(1, 3))):
            payload = data.draw(payloads)
            if isinstance(payload, tuple):
                payload = broken(payload[0], payload[1], data)
            network.raw_put(key, payload)
            sent += 1
            expected_rejections += sum(1 for e, _ in network.subscriptions if key_matches(e, key))
    outcome = world.play()
    assert [r.as_json() for r in outcome.records] == [r.as_json() for r in play(game).records]
    rejected = sum(sum(node.bus.counters.rejected.values()) for node in [world, *robots])
    assert rejected == expected_rejections
    assert sent > 0


def test_a_leader_turn_with_a_cue_out_of_range_or_none_is_counted_and_dropped():
    game = GameSettings(robots=2, words=2, seed=3, iterations=5)
    network = FakeNetwork()
    world, robots = build(game, network)
    assert world.wait_for_troupe(timeout_secs=1.0)
    for cue in (10**30, None):
        turn = Turn(run=RUN, iteration=1, robot="leader", cue=cue)
        network.raw_put(keys.turn(RUN, "leader"), turn.model_dump_json().encode())
    assert robots[0].counters["invalid_cue"] == 2
    assert world.play().completed
