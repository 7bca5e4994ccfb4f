"""Scenarios through real processes: same records and same trajectories as in-process."""

import json

import pytest

from schemas.settings import GameSettings
from tests.helpers import run_troupe
from world.engine import play

pytestmark = pytest.mark.integration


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
    logged = [
        json.loads(line)["poses"] for line in (run_dir / "log.jsonl").read_text().splitlines()
    ]
    simulated = [
        {r: [round(p.x_m, 4), round(p.y_m, 4), round(p.heading_rad, 4)] for r, p in poses.items()}
        for poses in expected.poses
    ]
    assert logged == simulated
