"""A troupe over real network stacks: three network namespaces joined by veth links, a router in
the hub, the world in one leaf, the robots in another, each host started by `talkbots launch`
from one plan, as on three machines."""

import json
import subprocess
import time

import pytest

from schemas.settings import GameSettings
from tests.helpers import kill_quietly, talkbots
from tests.netns import Network, hub_and_leaves
from world.engine import play

pytestmark = pytest.mark.integration

GAME = {"robots": 3, "words": 2, "seed": 11, "iterations": 80}
#: Each namespace is a host of its own: nothing else can hold a port inside it.
PORT = 7447


def write_plan(path, network: Network, *, scheme: str) -> None:
    game = "\n".join(f"{k} = {v}" for k, v in GAME.items())
    stage, troupe = network.hub_address["stage"], network.hub_address["troupe"]
    path.write_text(
        f'run = "netns"\n\n[game]\n{game}\n\n'
        f'[[hosts]]\nname = "hub"\nrouter = true\nlisten = ["{scheme}/0.0.0.0:{PORT}"]\n\n'
        f'[[hosts]]\nname = "stage"\nworld = true\nconnect = ["{scheme}/{stage}:{PORT}"]\n\n'
        f'[[hosts]]\nname = "troupe"\nrobots = ["leader", "f1", "f2"]\n'
        f'connect = ["{scheme}/{troupe}:{PORT}"]\n',
        encoding="utf-8",
    )


def run_over_namespaces(tmp_path, network: Network, *extra: str) -> dict:
    """Start each host's share in its namespace; wait for all; the world host's summary."""
    plan = tmp_path / "plan.toml"
    write_plan(plan, network, scheme="tls" if extra else "tcp")
    launched = {}
    for host in ("hub", "stage", "troupe"):
        log = (tmp_path / f"{host}.log").open("w")
        argv = talkbots("launch", str(plan), "--host", host, "--runs-dir", str(tmp_path / host))
        launched[host] = subprocess.Popen(
            network.command(host, [*argv, *extra]), stdout=log, stderr=subprocess.STDOUT
        )
    try:
        for host in ("stage", "troupe", "hub"):
            code = launched[host].wait(timeout=200)
            assert code == 0, f"{host}: {(tmp_path / f'{host}.log').read_text()[-3000:]}"
    finally:
        for process in launched.values():
            kill_quietly(process.pid, 9)
            process.wait(timeout=30)
    return json.loads((tmp_path / "stage" / "netns" / "summary.json").read_text())


def records(tmp_path) -> list[dict]:
    lines = (tmp_path / "stage" / "netns" / "log.jsonl").read_text().splitlines()
    keep = ("iteration", "cue", "leader_action", "word", "follower_actions", "heard")
    return [{k: json.loads(line)[k] for k in (*keep, "reinforcement")} for line in lines]


def expected_records() -> list[dict]:
    return [r.as_json() for r in play(GameSettings(**GAME)).records]


@pytest.mark.timeout(300)
def test_three_hosts_over_veth_equal_the_single_machine_run(tmp_path):
    with hub_and_leaves("stage", "troupe") as network:
        started = time.monotonic()
        summary = run_over_namespaces(tmp_path, network)
    assert summary["outcome"] == "completed"
    assert records(tmp_path) == expected_records()
    assert summary["convergence_iteration"] == play(GameSettings(**GAME)).convergence_iteration
    print(
        f"\nthree namespaces: {summary['iterations_per_second']:.0f} iterations/s "
        f"({time.monotonic() - started:.1f} s in all)"
    )


@pytest.mark.timeout(300)
def test_twenty_percent_loss_between_hosts_slows_the_run_but_loses_nothing(tmp_path):
    with hub_and_leaves("stage", "troupe") as network:
        network.drop("troupe", 20)
        summary = run_over_namespaces(tmp_path, network)
        dropped = network.dropped("troupe")
    assert dropped > 0, "the loss rule dropped nothing"
    assert summary["outcome"] == "completed"
    assert records(tmp_path) == expected_records()
    print(
        f"\n20% loss: {summary['iterations_per_second']:.0f} iterations/s, "
        f"{dropped} packets dropped on the robots' link"
    )


@pytest.mark.timeout(300)
def test_a_secure_troupe_over_namespaces(tmp_path):
    with hub_and_leaves("stage", "troupe") as network:
        credentials = tmp_path / "credentials"
        hosts = [
            f for leaf in ("stage", "troupe") for f in ("--router-host", network.hub_address[leaf])
        ]
        subprocess.run(
            talkbots("secure", "init", str(credentials), "--robots", "3", *hosts),
            check=True,
            timeout=60,
        )
        summary = run_over_namespaces(tmp_path, network, "--secure", str(credentials))
    assert summary["outcome"] == "completed"
    assert records(tmp_path) == expected_records()
    print(f"\nsecure, three namespaces: {summary['iterations_per_second']:.0f} iterations/s")
