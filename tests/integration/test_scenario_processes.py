"""Scenarios through real processes: same records and same trajectories as in-process."""

import json
import subprocess

import pytest

from schemas.settings import GameSettings
from tests.helpers import run_troupe, talkbots
from world.engines.scalar import play

pytestmark = pytest.mark.integration


def logged_and_simulated_poses(run_dir, expected):
    """The poses the world logged, and those the in-process run simulated, rounded alike."""
    logged = [
        json.loads(line)["poses"] for line in (run_dir / "log.jsonl").read_text().splitlines()
    ]
    simulated = [
        {r: [round(p.x_m, 4), round(p.y_m, 4), round(p.heading_rad, 4)] for r, p in poses.items()}
        for poses in expected.poses
    ]
    return logged, simulated


@pytest.mark.timeout(180)
@pytest.mark.parametrize("scenario", ["paper", "bright-dark-warm", "context-words"])
def test_scenario_in_processes_equals_in_process(tmp_path, scenario):
    run = run_troupe(
        tmp_path, "--scenario", scenario, "--robots", "3", "--seed", "6", "--iterations", "60"
    )
    document, run_dir = run.document, run.run_dir
    settings = GameSettings.model_validate_json(json.dumps(document["settings"]))
    expected = play(settings, physics=True)
    assert document["records"] == [r.as_json() for r in expected.records]
    logged, simulated = logged_and_simulated_poses(run_dir, expected)
    assert logged == simulated


@pytest.mark.timeout(180)
@pytest.mark.parametrize("learner", ["holistic", "compositional"])
def test_compositional_scenario_in_processes_equals_in_process(tmp_path, learner):
    """Two-word utterances over the radio, manners as wheel speeds, a held-out combination."""
    flags = ("--scenario", "compositional", "--learner", learner, "--leader", "bound")
    run = run_troupe(
        tmp_path, *flags, "--robots", "3", "--held-out", "1", "--seed", "0", "--iterations", "150"
    )
    document, run_dir = run.document, run.run_dir
    settings = GameSettings.model_validate_json(json.dumps(document["settings"]))
    expected = play(settings, physics=True)
    assert document["records"] == [r.as_json() for r in expected.records]
    if learner == "compositional":
        assert expected.convergence_iteration is not None
    held_out = settings.held_out_cues[0]
    assert all(r.cue != held_out for r in expected.records)
    assert run.summary["lexicon"]["held_out_success"] == (1.0 if learner == "compositional" else 0)
    logged, simulated = logged_and_simulated_poses(run_dir, expected)
    assert logged == simulated
    printed = subprocess.run(
        talkbots("lexicon", str(run_dir)), capture_output=True, text=True, timeout=60, check=True
    ).stdout
    assert "topographic_similarity" in printed
    assert "quickly" in printed


@pytest.mark.timeout(180)
def test_the_odometer_in_processes_makes_the_in_process_choices_through_a_change(tmp_path):
    """Each robot process holds one digit of the search; a changed task is relearned by
    recalling the other cue's pair, as in the in-process engine."""
    new_task = tmp_path / "swapped.toml"
    new_task.write_text('appropriate = [["straight", "straight"], ["spin", "spin"]]\n')
    flags = ("--learner", "odometer", "--robots", "2", "--words", "2", "--seed", "3")
    change = ("--task-change-at", "40", "--new-task", str(new_task))
    run = run_troupe(tmp_path, *flags, *change, "--iterations", "80")
    settings = GameSettings.model_validate_json(json.dumps(run.document["settings"]))
    expected = play(settings, physics=True)
    assert run.document["records"] == [r.as_json() for r in expected.records]
    assert expected.convergence_iteration is not None
    assert expected.relearning_iterations is not None
