"""A troupe watched with zenoh's own command line client, as docs/protocol.md says."""

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import (
    kill_quietly,
    kill_with_descendants,
    line_count,
    start_paced_troupe,
    wait_until,
)

pytestmark = pytest.mark.integration

ZENOH_CLI = str(Path(sys.executable).with_name("zenoh"))


def playing(runs: Path) -> bool:
    return any(line_count(log) >= 2 for log in runs.glob("*/log.jsonl"))


@pytest.mark.timeout(90)
def test_zenoh_cli_shows_a_live_troupes_messages_as_json(tmp_path):
    runs = tmp_path / "runs"
    launcher = start_paced_troupe(runs, "--pace", "20", "--dashboard", "none")
    watcher = None
    try:
        # The launcher writes the endpoint before the world listens on it: wait for play.
        wait_until(lambda: playing(runs), timeout_secs=60, what="two iterations")
        (endpoint_file,) = runs.glob("*/endpoint")
        endpoint = endpoint_file.read_text().strip()
        # No multicast scouting: the test's traffic stays on 127.0.0.1.
        session = ["--mode", "client", "--connect", endpoint]
        session += ["--cfg", "scouting/multicast/enabled:false"]
        watcher = subprocess.Popen(
            [ZENOH_CLI, *session, "subscribe", "-k", "talkbots/**", "--decoder", "json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert watcher.stdout is not None
        kinds: set[str] = set()
        while not {"turn", "radio", "action"} <= kinds:
            line = watcher.stdout.readline()
            assert line, f"zenoh-cli ended (exit {watcher.poll()})"
            message = json.loads(line)
            assert message["run"] == endpoint_file.parent.name
            kinds.add(message["kind"])
        launcher.send_signal(signal.SIGINT)
        assert launcher.wait(timeout=60) == 130
    finally:
        kill_with_descendants(launcher.pid)
        if watcher is not None:
            kill_quietly(watcher.pid, signal.SIGKILL)
