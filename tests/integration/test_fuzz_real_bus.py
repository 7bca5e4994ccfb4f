"""Garbage on every key of a live troupe over zenoh: counted as rejected, run unchanged."""

import threading

import pytest

from bus import keys
from bus.session import ZenohBus
from schemas.settings import GameSettings
from schemas.transport import TransportSettings
from tests.helpers import finished_run, line_count, start_paced_troupe, wait_until
from world.engines.scalar import play

pytestmark = pytest.mark.integration

GARBAGE = [b"", b"{", b"\xff\xfe", b'{"kind": "cue"}', b"[1, 2, 3]", b"x" * 200_000]


@pytest.mark.timeout(180)
def test_a_live_troupe_rejects_garbage_on_every_key_and_is_unchanged(tmp_path):
    runs = tmp_path / "runs"
    launcher = start_paced_troupe(
        runs,
        "--seed",
        "9",
        "--iterations",
        "80",
        "--pace",
        "40",
        "--run-id",
        "fuzz",
        "--json",
        str(tmp_path / "run.json"),
    )
    try:
        run_dir = runs / "fuzz"
        wait_until(
            lambda: line_count(run_dir / "log.jsonl") >= 5,
            timeout_secs=60,
            what="the run to be live",
        )
        endpoint = (run_dir / "endpoint").read_text().strip()
        targets = [
            keys.reinforcement("fuzz"),
            keys.control("fuzz"),
            *(keys.turn("fuzz", r) for r in ("leader", "f1")),
            keys.followers_turn("fuzz"),
            *(keys.action("fuzz", r) for r in ("leader", "f1", "f2")),
            keys.radio_tx("fuzz", "leader"),
            keys.status("fuzz", "f1"),
            keys.table("fuzz", "f2"),
            keys.radio_stats("fuzz", "f1"),
        ]
        with ZenohBus(TransportSettings(connect=(endpoint,))) as fuzzer:
            # Seeing every robot's token means this peer has met them, so its puts reach them.
            seen: set[str] = set()
            everyone = threading.Event()

            def on_presence(key: str, alive: bool) -> None:
                seen.add(key.split("/")[-2])
                if seen >= {"leader", "f1", "f2"}:
                    everyone.set()

            fuzzer.watch_presence(keys.alive("fuzz", keys.ANY) + "/*", on_presence)
            assert everyone.wait(30), f"the fuzzer only met {sorted(seen)}"
            for key in targets:
                for payload in GARBAGE:
                    fuzzer.put_raw(key, payload)
        assert launcher.wait(timeout=120) == 0, (tmp_path / "launcher.err").read_text()
    finally:
        launcher.kill()
    document, summary = finished_run(tmp_path, run_dir)
    expected = play(GameSettings(robots=3, words=2, seed=9, iterations=80))
    assert document["records"] == [r.as_json() for r in expected.records]
    assert sum(summary["messages"]["world"]["rejected"].values()) > 0
    robots_rejected = sum(c.get("rejected_payloads", 0) for c in summary["robot_counters"].values())
    assert robots_rejected > 0
