"""A troupe over real network stacks: three network namespaces joined by veth links, a router in
the hub, the world in one leaf, the robots in another, each host started by `talkbots launch`
from one plan, as on three machines."""

import itertools
import json
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from deploy.rigs.netns import (
    NamespacesUnavailable,
    Network,
    heal,
    hub_and_leaves,
    launch_over_namespaces,
    start_shares,
    write_plan,
)
from schemas.settings import GameSettings
from tests.helpers import kill_quietly, line_count, talkbots, wait_until
from world.engines.scalar import play

pytestmark = pytest.mark.integration

GAME = GameSettings(robots=3, words=2, seed=11, iterations=80)


@contextmanager
def namespaces(*leaves: str) -> Iterator[Network]:
    try:
        with hub_and_leaves(*leaves) as network:
            yield network
    except NamespacesUnavailable as reason:
        pytest.skip(f"{reason} (CI runs the suite as root)")


def run_over_namespaces(tmp_path, network: Network, secure=None) -> dict:
    return launch_over_namespaces(tmp_path, network, GAME, secure=secure)


def records(tmp_path) -> list[dict]:
    lines = (tmp_path / "stage" / "netns" / "log.jsonl").read_text().splitlines()
    keep = ("iteration", "cue", "leader_action", "word", "follower_actions", "heard")
    return [{k: json.loads(line)[k] for k in (*keep, "reinforcement")} for line in lines]


def expected_records() -> list[dict]:
    return [r.as_json() for r in play(GAME).records]


@pytest.mark.timeout(300)
def test_three_hosts_over_veth_equal_the_single_machine_run(tmp_path):
    with namespaces("stage", "troupe") as network:
        started = time.monotonic()
        summary = run_over_namespaces(tmp_path, network)
    assert summary["outcome"] == "completed"
    assert records(tmp_path) == expected_records()
    assert summary["convergence_iteration"] == play(GAME).convergence_iteration
    print(
        f"\nthree namespaces: {summary['iterations_per_second']:.0f} iterations/s "
        f"({time.monotonic() - started:.1f} s in all)"
    )


@pytest.mark.timeout(300)
def test_twenty_percent_loss_between_hosts_slows_the_run_which_still_completes(tmp_path):
    """TCP retransmits through 20% loss each way; most runs equal the clean one, but a stall
    past the 10 s lease (several losses of one segment in a row) drops a robot's link for a
    moment: then it catches up, the run goes on, and the audit still balances."""
    with namespaces("stage", "troupe") as network:
        network.drop("troupe", 20)
        summary = run_over_namespaces(tmp_path, network)
        dropped = network.dropped("troupe")
    assert dropped > 0, "the loss rule dropped nothing"
    assert summary["outcome"] == "completed"
    logged = records(tmp_path)
    assert [r["iteration"] for r in logged] == list(range(1, GAME.iterations + 1))
    run_dir = tmp_path / "stage" / "netns"
    audit = subprocess.run(
        talkbots("check", str(run_dir)), capture_output=True, text=True, timeout=60
    )
    # A robot stays until the world acknowledges its final messages (it once left with them
    # under this loss): every check holds.
    assert "FAILED" not in audit.stdout, audit.stdout
    same = logged == expected_records()
    print(
        f"\n20% loss: {summary['iterations_per_second']:.1f} iterations/s, {dropped} packets "
        f"dropped on the robots' link, {'equal to' if same else 'diverged from'} the clean run"
    )


@pytest.mark.timeout(300)
def test_a_secure_troupe_over_namespaces(tmp_path):
    with namespaces("stage", "troupe") as network:
        credentials = tmp_path / "credentials"
        hosts = [
            f for leaf in ("stage", "troupe") for f in ("--router-host", network.hub_address[leaf])
        ]
        subprocess.run(
            talkbots("secure", "init", str(credentials), "--robots", "3", *hosts),
            check=True,
            timeout=60,
        )
        summary = run_over_namespaces(tmp_path, network, secure=credentials)
    assert summary["outcome"] == "completed"
    assert records(tmp_path) == expected_records()
    print(f"\nsecure, three namespaces: {summary['iterations_per_second']:.0f} iterations/s")


def start_sshd(tmp_path, network: Network, leaf: str, client_key) -> subprocess.Popen:
    """A real sshd in a leaf namespace, letting in `client_key` as root."""
    folder = tmp_path / f"sshd-{leaf}"
    folder.mkdir()
    subprocess.run(
        ["ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-f", str(folder / "host_key")],
        check=True,
        timeout=30,
    )
    (folder / "authorized_keys").write_text(client_key.with_suffix(".pub").read_text())
    address = network.hub_address[leaf].rsplit(".", 1)[0] + ".2"
    (folder / "sshd_config").write_text(
        f"Port 22\nListenAddress {address}\nHostKey {folder / 'host_key'}\n"
        f"AuthorizedKeysFile {folder / 'authorized_keys'}\nPermitRootLogin prohibit-password\n"
        "PasswordAuthentication no\nKbdInteractiveAuthentication no\nUsePAM no\n"
        f"StrictModes no\nPidFile {folder / 'sshd.pid'}\n"
    )
    Path("/run/sshd").mkdir(exist_ok=True)  # sshd's privilege-separation directory
    log = folder / "sshd.log"
    sshd = subprocess.Popen(
        network.command(leaf, ["/usr/sbin/sshd", "-D", "-e", "-f", str(folder / "sshd_config")]),
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
    )
    wait_until(
        lambda: "Server listening" in log.read_text() or sshd.poll() is not None,
        timeout_secs=30,
        what=f"sshd in {leaf}",
    )
    assert sshd.poll() is None, log.read_text()
    return sshd


@pytest.mark.timeout(300)
def test_launch_over_ssh_starts_every_hosts_share(tmp_path):
    if shutil.which("sshd") is None and not Path("/usr/sbin/sshd").exists():
        pytest.skip("needs openssh-server (make test installs it)")
    with namespaces("stage", "troupe") as network:
        client_key = tmp_path / "client_key"
        subprocess.run(
            ["ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-f", str(client_key)],
            check=True,
            timeout=30,
        )
        daemons = [start_sshd(tmp_path, network, leaf, client_key) for leaf in ("stage", "troupe")]
        try:
            plan = tmp_path / "plan.toml"
            write_plan(plan, network, GAME, scheme="tcp")
            command = f"cd {Path.cwd()} && {sys.executable} -m deploy.cli"
            text = plan.read_text()
            for leaf in ("stage", "troupe"):
                address = network.hub_address[leaf].rsplit(".", 1)[0] + ".2"
                text = text.replace(
                    f'name = "{leaf}"\n',
                    f'name = "{leaf}"\nssh = "root@{address}"\ncommand = "{command}"\n',
                )
            plan.write_text(text)
            options = [
                f"IdentityFile={client_key}",
                "StrictHostKeyChecking=no",
                "UserKnownHostsFile=/dev/null",
            ]
            runs = tmp_path / "runs"
            launcher = subprocess.run(
                network.command(
                    "hub",
                    talkbots(
                        "launch",
                        str(plan),
                        "--ssh",
                        "--runs-dir",
                        str(runs),
                        *(f for o in options for f in ("--ssh-option", o)),
                    ),
                ),
                capture_output=True,
                text=True,
                timeout=240,
            )
        finally:
            for sshd in daemons:
                kill_quietly(sshd.pid, 15)
                sshd.wait(timeout=30)
    assert launcher.returncode == 0, launcher.stderr + "".join(
        p.read_text() for p in (runs / "netns").glob("launch-*.log")
    )
    for host in ("hub", "stage", "troupe"):
        assert f"{host}: ended well" in launcher.stderr
    lines = (runs / "netns" / "log.jsonl").read_text().splitlines()
    keep = ("iteration", "cue", "leader_action", "word", "follower_actions", "heard")
    logged = [{k: json.loads(line)[k] for k in (*keep, "reinforcement")} for line in lines]
    assert logged == expected_records()


@pytest.mark.timeout(300)
def test_a_partition_longer_than_the_lease_pauses_the_run_which_recovers_when_it_heals(tmp_path):
    game = GameSettings(robots=3, words=2, seed=11, iterations=120)
    run_dir = tmp_path / "stage" / "netns"
    with namespaces("stage", "troupe") as network:
        shares = start_shares(tmp_path, network, game, pace=10)
        try:
            wait_until(
                lambda: line_count(run_dir / "log.jsonl") >= 20, timeout_secs=90, what="the run"
            )
            network.drop("troupe", 100)  # the robots' host is cut off from the router
            wait_until(
                lambda: "pausing" in (run_dir / "world.log").read_text(),
                timeout_secs=60,
                what="the world to see the robots gone (the lease is 10 s)",
            )
            heal(network, "troupe")
            summary = shares.wait()
        finally:
            shares.end()
    assert summary["outcome"] == "completed"
    assert summary["paused_seconds"] > 0
    records = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in records] == list(range(1, 121))
    gaps = [b["at"] - a["at"] for a, b in itertools.pairwise(records)]
    assert max(gaps) > 8, "no pause as long as the partition"
    world_log = (run_dir / "world.log").read_text()
    assert "is back" in world_log and "resuming" in world_log
    audit = subprocess.run(
        talkbots("check", str(run_dir)), capture_output=True, text=True, timeout=60
    )
    assert audit.returncode == 0, audit.stdout
