import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from deploy.cli import main


def run_cli(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_in_process_run_prints_table_and_lexicon_and_writes_json(tmp_path):
    path = tmp_path / "run.json"
    result = run_cli(
        "run", "--in-process", "--robots", "2", "--words", "2", "--seed", "7", "--json", str(path)
    )
    assert result.exit_code == 0
    assert "The run, as the paper's Table 1" in result.output
    assert "Follower f1: word -> action" in result.output
    document = json.loads(path.read_text())
    assert set(document) >= {"settings", "records", "convergence_iteration", "lexicon", "tables"}
    assert set(document["records"][0]) >= {
        "cue",
        "leader_action",
        "word",
        "follower_actions",
        "reinforcement",
    }
    assert f"Converged at iteration {document['convergence_iteration']}." in result.output


def test_sweep_writes_its_statistics(tmp_path):
    path = tmp_path / "sweep.json"
    result = run_cli("sweep", "--robots", "3", "--words", "2", "--seeds", "50", "--json", str(path))
    assert result.exit_code == 0
    document = json.loads(path.read_text())
    assert set(document["convergence"]) >= {
        "mean",
        "median",
        "p5",
        "p95",
        "min",
        "max",
        "not_converged",
    }
    assert len(document["per_seed"]) == 50
    assert document["game_iterations_per_second"] > 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robots", "0"], "talkbots: error: robots: Input should be greater than or equal to 2"),
        (["--z", "-1"], "talkbots: error: z: Input should be greater than 0"),
        (
            ["--iterations", "0"],
            "talkbots: error: iterations: Input should be greater than or equal to 1",
        ),
    ],
)
def test_bad_settings_give_one_line_and_exit_code_2(args, message):
    completed = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "run", "--in-process", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert completed.returncode == 2
    assert completed.stderr.strip() == message


def test_bad_task_file_names_the_file(tmp_path):
    path = tmp_path / "task.toml"
    path.write_text('appropriate = [["spin", "fly"], ["spin", "spin"]]\n')
    completed = subprocess.run(
        [sys.executable, "-m", "deploy.cli", "run", "--in-process", "--task", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert completed.returncode == 2
    assert completed.stderr.strip().startswith(f"talkbots: error: task file {path}: cue 0: unknown")
