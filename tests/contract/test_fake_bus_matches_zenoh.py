"""The in-memory bus that node tests run on behaves as the zenoh bus does."""

import contextlib
import threading

import pytest
import zenoh

from bus import keys
from bus.fake import FakeBus, FakeNetwork, key_matches
from bus.session import ZenohBus
from deploy.launch import free_port
from schemas.messages import Action, Turn
from schemas.transport import TransportSettings
from tests.helpers import wait_until

RUN = "contract"


@contextlib.contextmanager
def fake_pair():
    network = FakeNetwork()
    with FakeBus(network) as a, FakeBus(network) as b:
        yield a, b, lambda: FakeBus(network)


@contextlib.contextmanager
def zenoh_pair():
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with (
        ZenohBus(TransportSettings(listen=(endpoint,))) as a,
        ZenohBus(TransportSettings(connect=(endpoint,))) as b,
    ):
        wait_until(
            lambda: len(list(b.session.info.peers_zid())) >= 1,
            timeout_secs=10,
            what="the two sessions to connect",
        )
        yield a, b, lambda: ZenohBus(TransportSettings(connect=(endpoint,))).__enter__()


def scenario(pair):
    """What bus `a` observes while bus `b` talks: messages, rejections, presence."""
    seen: list[object] = []
    changed = threading.Event()

    def note(item):
        seen.append(item)
        changed.set()

    with pair() as (a, b, another):
        a.subscribe(keys.action(RUN, keys.ANY), Action, lambda m: note(("action", m.robot)))
        a.watch_presence(keys.alive(RUN, keys.ANY) + "/*", lambda k, up: note(("alive", k, up)))
        late = another()
        late.declare_presence(keys.alive(RUN, "f2") + "/i2")
        wait_until(
            lambda: ("alive", "talkbots/contract/alive/f2/i2", True) in seen,
            timeout_secs=10,
            what="the first token",
        )
        send_action = b.sender(keys.action(RUN, "f1"))
        b.sender(keys.turn(RUN, "leader"))(  # a does not listen here
            Turn(run=RUN, iteration=1, robot="leader", cue=0)
        )
        send_action(Action(run=RUN, iteration=1, robot="f1", instance="i", action=0))
        b.put_raw(keys.action(RUN, "f1"), b"{broken")
        send_action(Action(run=RUN, iteration=2, robot="f1b", instance="i", action=1))
        wait_until(lambda: ("action", "f1b") in seen, timeout_secs=10, what="the actions")
        late.close()
        wait_until(
            lambda: ("alive", "talkbots/contract/alive/f2/i2", False) in seen,
            timeout_secs=15,
            what="the token to go",
        )
        return seen, a.counters.as_dict()["received"], a.counters.as_dict()["rejected"]


@pytest.mark.timeout(60)
def test_fake_bus_observes_what_zenoh_observes():
    assert scenario(fake_pair) == scenario(zenoh_pair)


@pytest.mark.parametrize(
    ("expression", "key"),
    [
        ("talkbots/r/robot/*/action", "talkbots/r/robot/f1/action"),
        ("talkbots/r/robot/*/action", "talkbots/r/robot/f1/radio/tx"),
        ("talkbots/r/alive/*/*", "talkbots/r/alive/f1/abc"),
        ("talkbots/r/alive/*/*", "talkbots/r/alive/f1"),
        ("talkbots/**", "talkbots/r/world/cue"),
        ("talkbots/r/**/tx", "talkbots/r/robot/leader/radio/tx"),
        ("talkbots/r/world/cue", "talkbots/r/world/tick"),
    ],
)
def test_key_matching_agrees_with_zenoh(expression, key):
    assert key_matches(expression, key) == zenoh.KeyExpr(expression).intersects(zenoh.KeyExpr(key))


@pytest.mark.timeout(60)
def test_messages_on_the_wire_are_labelled_json():
    with zenoh_pair() as (a, b, _):
        got: list[zenoh.Sample] = []
        arrived = threading.Event()

        def on_sample(sample: zenoh.Sample) -> None:
            got.append(sample)
            arrived.set()

        a.session.declare_subscriber(keys.action(RUN, keys.ANY), on_sample)
        send = b.sender(keys.action(RUN, "f1"))
        wait_until(send.listened, timeout_secs=10, what="the subscriber to be seen")
        send(Action(run=RUN, iteration=1, robot="f1", instance="i", action=0))
        assert arrived.wait(10)
        assert str(got[0].encoding) == str(zenoh.Encoding.APPLICATION_JSON)
