"""A secure troupe: mutual TLS through a router that enforces the access control of
`talkbots secure init`. Without credentials nobody connects; with a robot's credentials nobody
publishes what is not that robot's."""

import json
import stat
import subprocess
import threading

import pytest

from bus import keys
from bus.session import BusUnavailable, ZenohBus
from schemas.messages import Action, RadioFrame, Reinforcement
from schemas.settings import GameSettings
from schemas.transport import TransportSettings
from tests.helpers import finished_run, line_count, start_paced_troupe, talkbots, wait_until
from world.engines.scalar import play

pytestmark = pytest.mark.integration

RUN = "secure"


@pytest.fixture(scope="module")
def credentials(tmp_path_factory):
    folder = tmp_path_factory.mktemp("credentials") / "troupe"
    subprocess.run(talkbots("secure", "init", str(folder), "--robots", "3"), check=True, timeout=60)
    return folder


@pytest.fixture(scope="module")
def outsiders(tmp_path_factory):
    """Credentials of the same shape from another CA."""
    folder = tmp_path_factory.mktemp("outsiders") / "troupe"
    subprocess.run(talkbots("secure", "init", str(folder)), check=True, timeout=60)
    return folder


def test_init_writes_owner_only_keys_and_refuses_to_overwrite_its_ca(credentials):
    manifest = json.loads((credentials / "manifest.json").read_text())
    assert manifest["ids"] == ["router", "world", "dashboard", "launcher", "leader", "f1", "f2"]
    for identity in [*manifest["ids"], "ca"]:
        mode = stat.S_IMODE((credentials / f"{identity}.key").stat().st_mode)
        assert mode == 0o600, identity
    again = subprocess.run(
        talkbots("secure", "init", str(credentials)), capture_output=True, text=True, timeout=60
    )
    assert again.returncode == 2
    assert again.stderr.strip().splitlines() == [
        f"talkbots: error: {credentials}: already holds a CA (ca.pem); use a new folder"
    ]


def test_a_secure_process_refuses_plain_endpoints_with_one_line(credentials):
    completed = subprocess.run(
        talkbots(
            "robot",
            "--id",
            "f1",
            "--role",
            "follower",
            "--run",
            RUN,
            "--mode",
            "client",
            "--connect",
            "tcp/127.0.0.1:7447",
            "--secure",
            str(credentials),
        ),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert completed.returncode == 2
    assert completed.stderr.strip().splitlines() == [
        "talkbots: error: --secure: endpoint tcp/127.0.0.1:7447 is not tls/HOST:PORT"
    ]


@pytest.mark.timeout(240)
def test_only_credentials_connect_and_a_robot_publishes_only_its_own_keys(
    tmp_path, credentials, outsiders
):
    runs = tmp_path / "runs"
    launcher = start_paced_troupe(
        runs,
        "--seed",
        "5",
        "--iterations",
        "150",
        "--pace",
        "15",
        "--run-id",
        RUN,
        "--secure",
        str(credentials),
        "--json",
        str(tmp_path / "run.json"),
    )
    forged_by_f2 = 0
    try:
        run_dir = runs / RUN
        wait_until(lambda: line_count(run_dir / "log.jsonl") >= 3, timeout_secs=90, what="the run")
        endpoint = (run_dir / "endpoint").read_text().strip()
        assert endpoint.startswith("tls/")
        port = endpoint.rsplit(":", 1)[1]

        def as_robot(identity: str) -> TransportSettings:
            return TransportSettings(
                mode="client", connect=(endpoint,), credentials=credentials, identity=identity
            )

        forged_action = Action(
            run=RUN, iteration=10**6, robot="f2", instance="forged", action=0, heard=0
        )
        with ZenohBus(as_robot("f1")) as f1, ZenohBus(as_robot("f2")) as f2:
            met = threading.Event()
            f1.watch_presence(
                keys.alive(RUN, "world") + "/*", lambda key, alive: alive and met.set()
            )
            assert met.wait(30), "f1's credentials never saw the world"
            # f1's certificate: a reward, f2's action, the leader's radio. All refused.
            f1.sender(keys.reinforcement(RUN))(
                Reinforcement(run=RUN, iteration=10**6, reinforcement=1)
            )
            f1.sender(keys.action(RUN, "f2"))(forged_action)
            f1.sender(keys.radio_tx(RUN, "leader"))(
                RadioFrame(run=RUN, iteration=10**6, sender="leader", instance="x", packets=(1,))
            )
            # The control: f2's own certificate on f2's key does reach the world (which drops
            # it, counted, as coming from an instance it did not accept).
            for _ in range(3):
                f2.sender(keys.action(RUN, "f2"))(forged_action)
                forged_by_f2 += 1
        # No certificate, plain TCP to the TLS port, a certificate of another CA: no session.
        for attempt in (
            TransportSettings(mode="client", connect=(endpoint,), connect_timeout_ms=3000),
            TransportSettings(
                mode="client", connect=(f"tcp/127.0.0.1:{port}",), connect_timeout_ms=3000
            ),
            TransportSettings(
                mode="client",
                connect=(endpoint,),
                connect_timeout_ms=3000,
                credentials=outsiders,
                identity="f1",
            ),
        ):
            with pytest.raises(BusUnavailable, match="Unable to connect"), ZenohBus(attempt):
                pass
        assert launcher.wait(timeout=150) == 0, (tmp_path / "launcher.err").read_text()
    finally:
        launcher.kill()
    document, summary = finished_run(tmp_path, run_dir)
    expected = play(GameSettings(robots=3, words=2, seed=5, iterations=150))
    assert document["records"] == [r.as_json() for r in expected.records]
    assert summary["world_counters"].get("duplicate_robot_id", 0) == forged_by_f2
    for robot_id, counters in summary["robot_counters"].items():
        assert counters.get("radio_from_impostor", 0) == 0, robot_id
        assert counters.get("missed_iterations", 0) == 0, robot_id
