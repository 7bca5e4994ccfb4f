"""Bad flags of this stop's commands: one line on stderr naming the problem, exit code 2."""

import subprocess
from pathlib import Path

import pytest

from tests.helpers import talkbots

PLAN = Path(__file__).resolve().parents[2] / "deploy" / "plans" / "two-hosts.toml"


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["launch", str(PLAN)], "launch: give either --host NAME or --ssh"),
        (
            ["launch", str(PLAN), "--host", "alpha", "--secure", "{tmp}"],
            "--secure: host 'alpha' has endpoint tcp/127.0.0.1:7447, not tls/HOST:PORT",
        ),
        (["check", "{tmp}"], "not a finished run"),
        (
            ["run", "--in-process", "--verbs", "3"],
            "verbs: --verbs, --modifiers and --held-out belong to --scenario compositional",
        ),
        (
            ["sweep", "--scenario", "compositional", "--cues", "5", "--seeds", "1"],
            "cues: the compositional scenario has verbs x modifiers = 3 x 2 = 6 cues, not 5",
        ),
        (
            ["run", "--in-process", "--radio-burst", "x"],
            "--radio-burst: expected ENTER,LEAVE probabilities, got 'x'",
        ),
        (["dashboard", "--run", "r"], "give exactly one of --save PATH, --spawn, --web, --url URL"),
        (
            ["dashboard", "--run", "r", "--run-dir", "{tmp}", "--web"],
            "give --run RUN (a live run) or --run-dir DIR (a finished one)",
        ),
        (
            ["population", "--in-process", "--robots", "4", "--dashboard", "save"],
            "population: --dashboard watches a population's processes, not --in-process",
        ),
        (["robot", "--id", "f1", "--role", "leader", "--run", "r"], "robot f1 cannot be a leader"),
        (["robot", "--id", "f/1", "--role", "follower", "--run", "r"], "id: String should match"),
    ],
)
def test_bad_flags_get_one_line(tmp_path, argv, message):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    completed = subprocess.run(talkbots(*argv), capture_output=True, text=True, timeout=50)
    assert completed.returncode == 2
    (line,) = completed.stderr.strip().splitlines()
    assert line.startswith("talkbots: error: ") and message in line


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["robot", "--id", "f1", "--role", "follower", "--run", "r"], "--checkpoint-min-secs"),
        (["bench"], "--repeats"),
    ],
)
def test_out_of_range_numbers_of_this_stop_are_refused_by_name(argv, flag):
    completed = subprocess.run(
        talkbots(*argv, flag, "-1"), capture_output=True, text=True, timeout=50
    )
    assert completed.returncode == 2
    assert f"Invalid value for '{flag}'" in completed.stderr


@pytest.mark.timeout(60)
def test_a_world_given_bad_settings_says_which_field_in_one_line(tmp_path):
    settings = tmp_path / "settings.json"
    settings.write_text('{"robots": 1}')
    argv = ["world", "--run", "r", "--settings", str(settings)]
    completed = subprocess.run(talkbots(*argv), capture_output=True, text=True, timeout=50)
    assert completed.returncode == 2
    (line,) = completed.stderr.strip().splitlines()
    assert (
        line == f"talkbots: error: {settings}: robots: Input should be greater than or equal to 2"
    )
