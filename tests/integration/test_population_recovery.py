"""A population's processes killed mid-run: an arena takes the run up from its log, a robot
from its checkpoint and its arenas' record of its games; the run ends as the in-process one."""

import json
import signal
import subprocess
from pathlib import Path

import pytest

from schemas.population import PopulationSettings
from tests.helpers import (
    command_of,
    descendants,
    kill_quietly,
    kill_with_descendants,
    line_count,
    talkbots,
    wait_until,
)
from world.engines.population import play_population

pytestmark = pytest.mark.integration

FLAGS = ("--robots", "8", "--arenas", "2", "--migration", "0.2", "--rounds", "90", "--seed", "5")


def killed_mid_run(tmp_path: Path, marker: str) -> tuple[dict, Path, int]:
    """The population's --json document and run folder after SIGKILLing, once 25 rounds are
    logged, the child whose argv holds `marker`; and the killed pid."""
    runs, path = tmp_path / "runs", tmp_path / "population.json"
    argv = talkbots(
        "population",
        *FLAGS,
        "--pace",
        "15",
        "--restart",
        "on-failure",
        "--run-id",
        "killed",
        "--runs-dir",
        str(runs),
        "--json",
        str(path),
    )
    with (tmp_path / "launcher.err").open("w") as errors:
        launcher = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=errors)
    run_dir = runs / "killed"
    try:
        wait_until(
            lambda: line_count(run_dir / "arena-0.jsonl") >= 25, timeout_secs=90, what="25 rounds"
        )
        victim = next(pid for pid in descendants(launcher.pid) if marker in command_of(pid))
        kill_quietly(victim, signal.SIGKILL)
        assert launcher.wait(timeout=200) == 0, (tmp_path / "launcher.err").read_text()[-3000:]
    finally:
        kill_with_descendants(launcher.pid)
    return json.loads(path.read_text()), run_dir, victim


@pytest.mark.timeout(300)
@pytest.mark.parametrize(
    "marker", ["--arena 1 --settings", "--index 3 --settings"], ids=["arena", "robot"]
)
def test_a_killed_population_process_is_restarted_and_the_run_is_the_in_process_one(
    tmp_path, marker
):
    document, run_dir, victim = killed_mid_run(tmp_path, marker)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "completed"
    settings = PopulationSettings.model_validate(document["summary"]["settings"])
    expected = play_population(settings)
    assert document["rounds"] == [r.model_dump(mode="json") for r in expected.records]
    audit = subprocess.run(talkbots("check", str(run_dir)), capture_output=True, text=True)
    assert audit.returncode == 0, audit.stdout
    assert "final tables" in audit.stdout
    assert victim not in [p["pid"] for p in summary["processes"]]  # its restart took over


@pytest.mark.timeout(120)
def test_ctrl_c_ends_a_population_and_every_process_it_started(tmp_path):
    runs = tmp_path / "runs"
    argv = talkbots(
        "population",
        "--robots",
        "6",
        "--arenas",
        "2",
        "--rounds",
        "5000",
        "--pace",
        "20",
        "--run-id",
        "stopped",
        "--runs-dir",
        str(runs),
    )
    with (tmp_path / "launcher.err").open("w") as errors:
        launcher = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=errors)
    try:
        log = runs / "stopped" / "arena-0.jsonl"
        wait_until(lambda: line_count(log) >= 5, timeout_secs=60, what="5 rounds")
        children = descendants(launcher.pid)
        launcher.send_signal(signal.SIGINT)
        assert launcher.wait(timeout=60) == 130
        assert not [pid for pid in children if Path(f"/proc/{pid}").exists()]
    finally:
        kill_with_descendants(launcher.pid)
    ended = json.loads((runs / "stopped" / "ended-population.json").read_text())
    assert ended["how"] == "signal" and set(ended["processes"].values()) == {130}
    assert json.loads((runs / "stopped" / "summary.json").read_text())["outcome"] == "signal"
