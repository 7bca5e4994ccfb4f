"""Launch plans: each host's share started by its own `talkbots launch`, here all on 127.0.0.1."""

import json
import subprocess
from pathlib import Path

import pytest

from deploy.launch import free_port
from schemas.settings import GameSettings
from tests.helpers import talkbots
from world.engines.scalar import play

pytestmark = pytest.mark.integration
PLANS = Path(__file__).resolve().parents[2] / "deploy" / "plans"


def plan_on_a_free_port(tmp_path: Path) -> Path:
    text = (PLANS / "two-hosts.toml").read_text().replace("7447", str(free_port()))
    path = tmp_path / "plan.toml"
    path.write_text(text)
    return path


def launch_in_background(tmp_path: Path, plan: Path, host: str) -> subprocess.Popen[str]:
    """`talkbots launch PLAN --host HOST`, its runs in tmp_path/HOST, its stderr piped."""
    argv = talkbots("launch", str(plan), "--host", host, "--runs-dir", str(tmp_path / host))
    return subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def launch_alpha_and_beta(tmp_path: Path, plan: Path):
    """Each host's `talkbots launch` of the plan, beta in the background: (alpha's completed
    process, beta's, beta's stderr)."""
    beta = launch_in_background(tmp_path, plan, "beta")
    try:
        alpha = subprocess.run(
            talkbots("launch", str(plan), "--host", "alpha", "--runs-dir", str(tmp_path / "alpha")),
            capture_output=True,
            text=True,
            timeout=150,
        )
        _, beta_err = beta.communicate(timeout=60)
    finally:
        beta.kill()
    return alpha, beta, beta_err


@pytest.mark.timeout(180)
def test_two_hosts_run_one_troupe_that_equals_the_in_process_run(tmp_path):
    plan = plan_on_a_free_port(tmp_path)
    alpha, beta, beta_err = launch_alpha_and_beta(tmp_path, plan)
    assert alpha.returncode == 0, alpha.stderr
    assert beta.returncode == 0, beta_err
    # A host whose share played the run before its watcher met the bus says "was present".
    assert "the whole troupe is present" in alpha.stderr or "the whole troupe was" in alpha.stderr
    assert "the whole troupe is present" in beta_err or "the whole troupe was" in beta_err
    run_dir = tmp_path / "alpha" / "two-hosts"
    records = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    expected = play(GameSettings(robots=3, words=2, seed=7, iterations=200))
    assert [
        {
            k: r[k]
            for k in (
                "iteration",
                "cue",
                "leader_action",
                "word",
                "follower_actions",
                "heard",
                "reinforcement",
            )
        }
        for r in records
    ] == [r.as_json() for r in expected.records]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t, "plan has no host 'gamma' (hosts: alpha, beta)"),
        (
            lambda t: t.replace('robots = ["f1", "f2"]', 'robots = ["f1", "leader"]'),
            "robot 'leader' is on both 'alpha' and 'beta'",
        ),
        (
            lambda t: t.replace("world = true", "world = false"),
            "no host runs the world (set world = true on one)",
        ),
        (
            lambda t: t.replace('robots = ["f1", "f2"]', 'robots = ["f1"]'),
            "no host runs robot(s) f2",
        ),
        (
            lambda t: t.replace('robots = ["f1", "f2"]', 'robots = ["f1", "f2", "f7"]'),
            "host 'beta' runs robot 'f7', which a troupe of 3 does not have (leader, f1, f2)",
        ),
    ],
)
def test_bad_plans_are_refused_with_a_line_naming_the_problem(tmp_path, edit, message):
    path = tmp_path / "plan.toml"
    path.write_text(edit((PLANS / "two-hosts.toml").read_text()))
    host = "gamma" if "gamma" in message else "alpha"
    completed = subprocess.run(
        talkbots("launch", str(path), "--host", host), capture_output=True, text=True, timeout=60
    )
    assert completed.returncode == 2
    assert completed.stderr.strip().endswith(message), completed.stderr
    assert len(completed.stderr.strip().splitlines()) == 1


@pytest.mark.timeout(180)
def test_a_population_over_two_hosts_by_plan_equals_the_in_process_run(tmp_path):
    from schemas.population import PopulationSettings
    from world.engines.population import arena_rounds, play_population, replayed

    text = (PLANS / "population-two-hosts.toml").read_text().replace("7457", str(free_port()))
    plan = tmp_path / "plan.toml"
    plan.write_text(text)
    alpha, beta, beta_err = launch_alpha_and_beta(tmp_path, plan)
    assert alpha.returncode == 0, alpha.stderr
    assert beta.returncode == 0, beta_err
    run_dir = tmp_path / "alpha" / "population-two-hosts"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "completed"
    settings = PopulationSettings.model_validate(summary["settings"])
    assert (settings.robots, settings.arenas, settings.seed) == (8, 2, 4)
    expected = play_population(settings)
    gathered = [json.loads(line) for line in (run_dir / "rounds.jsonl").read_text().splitlines()]
    assert {line["arena"] for line in gathered} == {0, 1}  # arena 1's log came from beta
    assert not (run_dir / "arena-1.jsonl").exists()
    played = replayed(settings, arena_rounds(run_dir, settings))
    assert [r.as_json() for r in played.records] == [r.as_json() for r in expected.records]
    assert summary["games"] == expected.summary().games


@pytest.mark.timeout(240)
def test_a_population_through_a_host_that_only_routes_equals_the_in_process_run(tmp_path):
    """A hub host runs the router alone (both arena hosts connect to it) and stops it once
    arena 0, the last to leave, has gone."""
    from schemas.population import PopulationSettings
    from world.engines.population import arena_rounds, play_population, replayed

    port = free_port()
    text = (PLANS / "population-two-hosts.toml").read_text().replace("7457", str(port))
    text = text.replace('router = true\nlisten = ["tcp/127.0.0.1:', 'connect = ["tcp/127.0.0.1:')
    text += f'\n[[hosts]]\nname = "hub"\nrouter = true\nlisten = ["tcp/127.0.0.1:{port}"]\n'
    plan = tmp_path / "plan.toml"
    plan.write_text(text)
    hub = launch_in_background(tmp_path, plan, "hub")
    try:
        alpha, beta, beta_err = launch_alpha_and_beta(tmp_path, plan)
        _, hub_err = hub.communicate(timeout=60)
    finally:
        hub.kill()
    assert alpha.returncode == 0, alpha.stderr
    assert beta.returncode == 0, beta_err
    assert hub.returncode == 0, hub_err
    run_dir = tmp_path / "alpha" / "population-two-hosts"
    settings = PopulationSettings.model_validate(
        json.loads((run_dir / "summary.json").read_text())["settings"]
    )
    played = replayed(settings, arena_rounds(run_dir, settings))
    expected = play_population(settings)
    assert [r.as_json() for r in played.records] == [r.as_json() for r in expected.records]


@pytest.mark.timeout(180)
def test_launch_ssh_starts_every_share_of_a_population_plan(tmp_path):
    # No host names an ssh target: every share starts on this machine, by the same path.
    text = (PLANS / "population-two-hosts.toml").read_text().replace("7457", str(free_port()))
    plan = tmp_path / "plan.toml"
    plan.write_text(text)
    runs = tmp_path / "runs"
    done = subprocess.run(
        talkbots("launch", str(plan), "--ssh", "--runs-dir", str(runs)),
        capture_output=True,
        text=True,
        timeout=150,
    )
    assert done.returncode == 0, done.stderr
    assert "alpha: ended well" in done.stderr and "beta: ended well" in done.stderr
    summary = json.loads((runs / "population-two-hosts" / "summary.json").read_text())
    assert summary["outcome"] == "completed" and summary["rounds"] == 60


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda t: t.replace("robots = [1, 3, 5, 7]", "robots = [1, 3, 5, 6]"),
            "robot 6 is on both 'alpha' and 'beta'",
        ),
        (lambda t: t.replace("arenas = [1]", "arenas = []"), "no host runs arena(s) 1"),
        (lambda t: t.replace("router = true", "router = false"), "one host with router = true"),
    ],
)
def test_a_bad_population_plan_gets_one_line(tmp_path, edit, message):
    plan = tmp_path / "plan.toml"
    plan.write_text(edit((PLANS / "population-two-hosts.toml").read_text()))
    result = subprocess.run(
        talkbots("launch", str(plan), "--host", "alpha"), capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
