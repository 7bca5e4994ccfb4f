"""A population as processes: arenas and robots over zenoh, equal to the in-process run."""

import json
import subprocess

import pytest

from schemas.population import PopulationSettings
from tests.helpers import talkbots
from world.engines.population import play_population

pytestmark = pytest.mark.integration


def population_run(tmp_path, *flags, timeout_secs=240):
    runs = tmp_path / "runs"
    path = tmp_path / "population.json"
    argv = talkbots("population", *flags, "--runs-dir", str(runs), "--json", str(path))
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_secs)
    assert done.returncode == 0, done.stderr[-2000:]
    (run_dir,) = runs.iterdir()
    return json.loads(path.read_text()), run_dir


@pytest.mark.timeout(300)
@pytest.mark.parametrize(
    "flags",
    [
        ("--robots", "8", "--arenas", "2", "--migration", "0.2", "--rounds", "40", "--seed", "3"),
        (
            "--robots",
            "9",
            "--arenas",
            "3",
            "--game-size",
            "3",
            "--migration",
            "0.1",
            "--rounds",
            "30",
            "--words",
            "3",
            "--topology",
            "router",
        ),
    ],
)
def test_a_distributed_population_plays_the_in_process_one(tmp_path, flags):
    document, run_dir = population_run(tmp_path, *flags)
    settings = PopulationSettings.model_validate(document["summary"]["settings"])
    expected = play_population(settings)
    assert document["rounds"] == [r.model_dump(mode="json") for r in expected.records]
    # The arenas' bodies stood where the in-process engine's did, every round.
    assert document["stages"] == expected.stages
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "completed"
    assert summary["rounds"] == settings.rounds and summary["games"] > 0
    roles = sorted(p["role"] for p in summary["processes"] if p["role"] != "router")
    assert roles == ["arena"] * settings.arenas + ["robot"] * settings.robots
    assert all(p["exit_code"] == 0 for p in summary["processes"])
    audit = subprocess.run(talkbots("check", str(run_dir)), capture_output=True, text=True)
    assert audit.returncode == 0, audit.stdout
    assert "FAILED" not in audit.stdout and "final tables" in audit.stdout


@pytest.mark.timeout(300)
def test_a_secure_population_plays_the_in_process_one(tmp_path):
    credentials = tmp_path / "credentials"
    made = subprocess.run(
        talkbots("secure", "init", str(credentials), "--robots", "6", "--arenas", "2"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert made.returncode == 0, made.stderr
    assert (credentials / "arena-1.pem").exists() and (credentials / "r5.key").exists()
    acl = json.loads((credentials / "acl.json5").read_text())
    assert {"arena-0", "arena-1", "r0", "r5"} <= {s["id"] for s in acl["subjects"]}
    document, run_dir = population_run(
        tmp_path,
        *("--robots", "6", "--arenas", "2", "--migration", "0.3", "--rounds", "20"),
        *("--secure", str(credentials), "--dashboard", "save"),
    )
    settings = PopulationSettings.model_validate(document["summary"]["settings"])
    expected = play_population(settings)
    assert document["rounds"] == [r.model_dump(mode="json") for r in expected.records]
    # The dashboard's certificate lets it watch: the arenas waited for it, it saved the rounds.
    assert (run_dir / "run.rrd").stat().st_size > 0
    dashboard = [p for p in document["summary"]["processes"] if p["role"] == "dashboard"]
    assert [p["exit_code"] for p in dashboard] == [0]
