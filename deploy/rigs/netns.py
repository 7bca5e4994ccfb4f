"""Hosts on one machine: network namespaces joined by veth links, each its own network stack,
for the tests and `talkbots bench-hosts` to run a troupe as over several machines.

A hub namespace in the middle (it runs the router), and leaf namespaces each on its own link
to it: leaf i is 10.77.i.2, the hub's end of that link 10.77.i.1. Needs root, iproute2 and,
for packet loss, nftables (this kernel has no netem: loss is an ingress drop rule).
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from schemas.processes import LaunchOptions, launch_argv
from schemas.runfiles import RunFolder
from schemas.settings import GameSettings

_created = itertools.count()
LAUNCH_TIMEOUT_SECS = 200


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


class NamespacesUnavailable(RuntimeError):
    """This machine cannot make the namespaces; the message says why."""


def check_namespaces() -> None:
    if os.geteuid() != 0:
        raise NamespacesUnavailable("network namespaces need root")
    for tool in ("ip", "nft"):
        if shutil.which(tool) is None:
            raise NamespacesUnavailable(f"network namespaces need {tool} (make test installs it)")


@dataclass
class Network:
    hub: str
    leaves: dict[str, str] = field(default_factory=dict)
    #: Per leaf: the hub's address on that leaf's link.
    hub_address: dict[str, str] = field(default_factory=dict)

    def namespace(self, host: str) -> str:
        return self.hub if host == "hub" else self.leaves[host]

    def command(self, host: str, argv: list[str]) -> list[str]:
        return ["ip", "netns", "exec", self.namespace(host), *argv]

    def drop(self, leaf: str, percent: int) -> None:
        """Lose `percent` of the packets on a leaf's link, both ways (ingress at each end)."""
        chance = "" if percent >= 100 else f"numgen random mod 100 < {percent}"
        for namespace, device in ((self.leaves[leaf], "uplink"), (self.hub, f"to-{leaf}")):
            rules = (
                "table netdev talkbots_loss {\n"
                f"  chain ingress_{device.replace('-', '_')} {{\n"
                f'    type filter hook ingress device "{device}" priority 0;\n'
                # IPv4 only: losing ARP too would leave whole seconds with no neighbour at all.
                f"    meta protocol ip {chance} counter drop\n"
                "  }\n"
                "}\n"
            )
            subprocess.run(
                ["ip", "netns", "exec", namespace, "nft", "-f", "-"],
                input=rules,
                text=True,
                check=True,
                capture_output=True,
                timeout=30,
            )

    def dropped(self, leaf: str) -> int:
        """Packets the loss rules have dropped so far on a leaf's link."""
        total = 0
        for namespace in (self.leaves[leaf], self.hub):
            listing = subprocess.run(
                [
                    "ip",
                    "netns",
                    "exec",
                    namespace,
                    "nft",
                    "list",
                    "table",
                    "netdev",
                    "talkbots_loss",
                ],
                text=True,
                capture_output=True,
                timeout=30,
            ).stdout
            total += sum(
                int(line.split("packets")[1].split()[0])
                for line in listing.splitlines()
                if "counter packets" in line
            )
        return total


@contextmanager
def hub_and_leaves(*leaves: str) -> Iterator[Network]:
    """Make the namespaces and links; delete them (and so every link) afterwards."""
    check_namespaces()
    tag = f"tb{os.getpid() % 100000}x{next(_created)}{uuid.uuid4().hex[:4]}"
    network = Network(hub=f"{tag}-hub")
    made: list[str] = []
    try:
        _ip("netns", "add", network.hub)
        made.append(network.hub)
        _ip("-n", network.hub, "link", "set", "lo", "up")
        for number, leaf in enumerate(leaves, start=1):
            namespace = f"{tag}-{leaf}"
            _ip("netns", "add", namespace)
            made.append(namespace)
            network.leaves[leaf] = namespace
            _ip(
                "link",
                "add",
                f"to-{leaf}",
                "netns",
                network.hub,
                "type",
                "veth",
                "peer",
                "name",
                "uplink",
                "netns",
                namespace,
            )
            hub_address, leaf_address = f"10.77.{number}.1", f"10.77.{number}.2"
            _ip("-n", network.hub, "addr", "add", f"{hub_address}/24", "dev", f"to-{leaf}")
            _ip("-n", namespace, "addr", "add", f"{leaf_address}/24", "dev", "uplink")
            _ip("-n", network.hub, "link", "set", f"to-{leaf}", "up")
            _ip("-n", namespace, "link", "set", "uplink", "up")
            _ip("-n", namespace, "link", "set", "lo", "up")
            network.hub_address[leaf] = hub_address
    except subprocess.CalledProcessError as error:
        for namespace in made:
            subprocess.run(["ip", "netns", "del", namespace], capture_output=True, timeout=30)
        reason = error.stderr.decode().strip()
        raise NamespacesUnavailable(f"cannot make network namespaces here: {reason}") from error
    try:
        yield network
    finally:
        for namespace in made:
            subprocess.run(["ip", "netns", "del", namespace], capture_output=True, timeout=30)


#: Each namespace is a host of its own: nothing else can hold a port inside it.
ROUTER_PORT = 7447
PLAN_RUN = "netns"


def write_plan(
    path: Path, network: Network, game: GameSettings, *, scheme: str, pace: float | None = None
) -> None:
    """hub: the router; stage: the world; troupe: every robot."""
    stage, troupe = network.hub_address["stage"], network.hub_address["troupe"]
    robots = ", ".join(f'"{r}"' for r in game.robot_ids)
    path.write_text(
        f'run = "{PLAN_RUN}"\n'
        + ("" if pace is None else f"pace = {pace}\n")
        + "\n[game]\n"
        + "".join(
            f"{k} = {json.dumps(v)}\n"
            for k, v in game.model_dump(mode="json").items()
            if k in ("robots", "words", "seed", "iterations")
        )
        + f'\n[[hosts]]\nname = "hub"\nrouter = true\nlisten = ["{scheme}/0.0.0.0:{ROUTER_PORT}"]\n'
        f'\n[[hosts]]\nname = "stage"\nworld = true\nconnect = ["{scheme}/{stage}:{ROUTER_PORT}"]\n'
        f'\n[[hosts]]\nname = "troupe"\nrobots = [{robots}]\n'
        f'connect = ["{scheme}/{troupe}:{ROUTER_PORT}"]\n',
        encoding="utf-8",
    )


@dataclass
class Shares:
    """Each host's `talkbots launch` process, started in its namespace."""

    folder: Path
    processes: dict[str, subprocess.Popen[bytes]]
    logs: dict[str, Path]

    def wait(self, timeout_secs: float = 200) -> dict[str, Any]:
        """Wait for every share; the world host's summary. RuntimeError names a failed host."""
        try:
            for host in ("stage", "troupe", "hub"):
                if self.processes[host].wait(timeout=timeout_secs) != 0:
                    tail = self.logs[host].read_text(errors="replace")[-2000:]
                    raise RuntimeError(f"host {host} failed: {tail}")
        finally:
            self.end()
        summary = RunFolder(self.folder / "stage" / PLAN_RUN).read_summary()
        return summary.model_dump(mode="json")

    def end(self) -> None:
        # Ctrl-C first: a launch ends its own children (they run in sessions of their own, so
        # killing the launch alone would leave them behind), then whatever is left is killed.
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in self.processes.values():
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=30)


def start_shares(
    folder: Path,
    network: Network,
    game: GameSettings,
    *,
    secure: Path | None = None,
    pace: float | None = None,
) -> Shares:
    """Start each host's share in its namespace with `talkbots launch`."""
    plan = folder / "plan.toml"
    write_plan(plan, network, game, scheme="tls" if secure else "tcp", pace=pace)
    shares = Shares(
        folder, {}, {host: folder / f"{host}.log" for host in ("hub", "stage", "troupe")}
    )
    for host, log_path in shares.logs.items():
        share = LaunchOptions(host_name=host, runs_dir=folder / host, secure=secure)
        argv = [sys.executable, "-m", "deploy.cli", *launch_argv(plan, share)]
        with log_path.open("wb") as log:
            shares.processes[host] = subprocess.Popen(
                network.command(host, argv), stdout=log, stderr=subprocess.STDOUT
            )
    return shares


def launch_over_namespaces(
    folder: Path, network: Network, game: GameSettings, *, secure: Path | None = None
) -> dict[str, Any]:
    """Run a troupe over the namespaces to its end; the world host's summary."""
    return start_shares(folder, network, game, secure=secure).wait(LAUNCH_TIMEOUT_SECS)


def heal(network: Network, leaf: str) -> None:
    """Remove the loss rules of a leaf's link."""
    for namespace in (network.leaves[leaf], network.hub):
        subprocess.run(
            ["ip", "netns", "exec", namespace, "nft", "delete", "table", "netdev", "talkbots_loss"],
            capture_output=True,
            timeout=30,
        )
