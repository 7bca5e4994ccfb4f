"""A partition on one machine: every TCP packet to or from one loopback port dropped, by an
nftables rule of our own (root only), so the world on that port and the robots connected to
it lose each other while the robots still reach one another."""

from __future__ import annotations

import os
import shutil
import subprocess


class PartitionUnavailable(RuntimeError):
    """This machine cannot cut the port: the message says why."""


def check_partitions() -> None:
    """Raise PartitionUnavailable, saying why, if this machine cannot cut a port."""
    if os.geteuid() != 0 or shutil.which("nft") is None:
        raise PartitionUnavailable("a partition needs root and nft (nftables)")
    probe = subprocess.run(["nft", "list", "tables"], capture_output=True, text=True, timeout=30)
    if probe.returncode != 0:
        raise PartitionUnavailable(f"nftables does not work here: {probe.stderr.strip()}")


class PortPartition:
    def __init__(self, port: int) -> None:
        check_partitions()
        self.port = port
        self.table = f"talkbots_partition_{port}"
        self.cut_now = False

    def _nft(self, *args: str, rules: str | None = None) -> None:
        subprocess.run(
            ["nft", *args], input=rules, text=True, check=True, capture_output=True, timeout=30
        )

    def cut(self) -> None:
        self._nft(
            "-f",
            "-",
            rules=(
                f"table inet {self.table} {{\n"
                "  chain input {\n"
                "    type filter hook input priority 0;\n"
                f"    tcp dport {self.port} drop\n"
                f"    tcp sport {self.port} drop\n"
                "  }\n"
                "}\n"
            ),
        )
        self.cut_now = True

    def heal(self) -> None:
        if self.cut_now:
            subprocess.run(
                ["nft", "delete", "table", "inet", self.table], capture_output=True, timeout=30
            )
            self.cut_now = False
