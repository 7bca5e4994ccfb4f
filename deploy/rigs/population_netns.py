"""A population over network namespaces: a router in the hub, and on each leaf host some of the
arenas and the robots first dealt to them, every process a client of the router, as on
separate machines. Robots that migrate play in an arena on the other host (a robot is its
process: it stays where it runs, its games move)."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel

from deploy.rigs.netns import ROUTER_PORT, Network
from schemas.flags import to_argv
from schemas.population import PopulationSettings
from schemas.population_processes import ArenaOptions, PopulationRobotOptions
from schemas.processes import RouterOptions
from schemas.transport import TransportSettings
from world.population import first_arenas

RUN = "population-netns"
#: Run in the hub: exits 0 once the router accepts connections (a retry pause between tries).
LISTENING = f"""
import socket, sys, time
for _ in range(300):
    with socket.socket() as probe:
        if probe.connect_ex(("127.0.0.1", {ROUTER_PORT})) == 0:
            sys.exit(0)
    time.sleep(0.1)
sys.exit(1)
"""


def entry(module: str, command: str, options: BaseModel) -> list[str]:
    """The argv of a process of ours (as deploy.launch starts them)."""
    return [sys.executable, "-m", module, "--log-level", "INFO", command, *to_argv(options)]


@dataclass
class PopulationOverNamespaces:
    run_dir: Path
    processes: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)

    def wait_for_arenas(self, timeout_secs: float) -> dict[str, int | None]:
        """Every process's exit code, after the arenas end (the rest are then ended)."""
        try:
            for name, process in self.processes.items():
                if name.startswith("arena-"):
                    process.wait(timeout=timeout_secs)
            for name, process in self.processes.items():
                if name[1:].isdigit():
                    process.wait(timeout=60)
        finally:
            self.end()
        return {name: process.returncode for name, process in self.processes.items()}

    def end(self) -> None:
        for process in self.processes.values():
            if process.poll() is None:
                process.terminate()
        for process in self.processes.values():
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=30)


def start_population_over(
    network: Network,
    settings: PopulationSettings,
    runs_dir: Path,
    hosts: dict[str, list[int]],
    *,
    secure: Path | None = None,
) -> PopulationOverNamespaces:
    """hosts: leaf -> the arenas it runs; each arena's first robots run beside it. secure: the
    credentials folder (talkbots secure init --arenas, the hub's addresses as router hosts):
    mutual TLS, the router enforcing the population's access control."""
    scheme = "tls" if secure else "tcp"
    run_dir = runs_dir / RUN
    run_dir.mkdir(parents=True, exist_ok=True)
    settings_path = run_dir / "population.json"
    settings_path.write_text(settings.model_dump_json(), encoding="utf-8")
    started = PopulationOverNamespaces(run_dir)
    dealt = first_arenas(settings.robots, settings.arenas)

    def spawn(host: str, name: str, argv: list[str]) -> None:
        with (run_dir / f"{name}.log").open("wb") as log:
            started.processes[name] = subprocess.Popen(
                network.command(host, argv), stdout=log, stderr=subprocess.STDOUT
            )

    router = RouterOptions(
        transport=TransportSettings(listen=(f"{scheme}/0.0.0.0:{ROUTER_PORT}",), credentials=secure)
    )
    spawn("hub", "router", entry("deploy.cli", "router", router))
    subprocess.run(
        network.command("hub", [sys.executable, "-c", LISTENING]), check=True, timeout=60
    )
    for host, arenas in hosts.items():
        client = TransportSettings(
            mode="client",
            connect=(f"{scheme}/{network.hub_address[host]}:{ROUTER_PORT}",),
            credentials=secure,
        )
        for arena in arenas:
            options = ArenaOptions(
                run=RUN,
                arena=arena,
                settings_path=settings_path,
                runs_dir=runs_dir,
                transport=client,
            )
            spawn(host, f"arena-{arena}", entry("world", "arena", options))
            for robot in (r for r, a in enumerate(dealt) if a == arena):
                robot_options = PopulationRobotOptions(
                    run=RUN, index=robot, settings_path=settings_path, transport=client
                )
                spawn(host, f"r{robot}", entry("agents", "population-robot", robot_options))
    return started
