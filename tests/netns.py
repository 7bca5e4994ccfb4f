"""Hosts for tests: network namespaces joined by veth links, each with its own network stack.

A hub namespace in the middle (it runs the router), and leaf namespaces each on its own link
to it: `leaf` i is 10.77.i.2, the hub's end of that link 10.77.i.1. Needs root, iproute2 and,
for packet loss, nftables (this kernel has no netem: loss is an ingress drop rule).
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import pytest

_created = itertools.count()


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


def skip_without_namespaces() -> None:
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (run the suite as root, as CI does)")
    for tool in ("ip", "nft"):
        if shutil.which(tool) is None:
            pytest.skip(f"network namespaces need {tool} (make test installs it)")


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
        for namespace, device in ((self.leaves[leaf], "uplink"), (self.hub, f"to-{leaf}")):
            rules = (
                "table netdev talkbots_loss {\n"
                f"  chain ingress_{device.replace('-', '_')} {{\n"
                f'    type filter hook ingress device "{device}" priority 0;\n'
                f"    numgen random mod 100 < {percent} counter drop\n"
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
    skip_without_namespaces()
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
        pytest.skip(f"cannot make network namespaces here: {error.stderr.decode().strip()}")
    try:
        yield network
    finally:
        for namespace in made:
            subprocess.run(["ip", "netns", "del", namespace], capture_output=True, timeout=30)
