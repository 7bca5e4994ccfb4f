"""`talkbots launch PLAN --host NAME` for a population's plan: this host's router, arenas and
robots, supervised until they end; the host of arena 0 writes the run's summary from the logs
arena 0 gathered."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from pydantic import BaseModel

from bus import keys
from deploy.launch.children import Child, child_command, wait_for_listener
from deploy.launch.plan import local, port_of, serve_until_gone, supervise_host
from deploy.launch.population import outcome
from deploy.launch.supervisor import Supervisor
from schemas.population_plan import PopulationHost, PopulationPlan
from schemas.population_processes import ArenaOptions, PopulationRobotOptions
from schemas.processes import RouterOptions
from schemas.transport import TransportSettings
from world.engines.population import arena_rounds, replayed

log = logging.getLogger("talkbots.launch")


def launch_population_host(
    plan: PopulationPlan, host: PopulationHost, *, runs_dir: Path, secure: Path | None
) -> int:
    run_dir = runs_dir / plan.run
    run_dir.mkdir(parents=True, exist_ok=True)
    settings_path = run_dir / "population.json"
    settings_path.write_text(plan.population.model_dump_json(indent=1), encoding="utf-8")
    with Supervisor(run_dir, who=f"launch {host.name}") as supervisor:

        def spawn(name: str, role: str, options: BaseModel) -> Child:
            command = child_command(options, log_level="INFO")
            return supervisor.spawn(run_dir, name, role, name, command)

        if host.router:
            router = RouterOptions(
                transport=TransportSettings(listen=host.listen, credentials=secure)
            )
            spawn("router", "router", router)
            for endpoint in host.listen:
                if not wait_for_listener(port_of(endpoint)):
                    log.error("the router is not listening on %s after 30 s", endpoint)
        connect = tuple(local(e) for e in host.listen) if host.router else host.connect
        client = TransportSettings(mode="client", connect=connect, credentials=secure)
        for arena in host.arenas:
            options = ArenaOptions(
                run=plan.run,
                arena=arena,
                settings_path=settings_path,
                runs_dir=runs_dir,
                transport=client,
                pace_hz=plan.pace,
            )
            spawn(f"arena-{arena}", "arena", options)
        for robot in host.robots:
            robot_options = PopulationRobotOptions(
                run=plan.run,
                index=robot,
                settings_path=settings_path,
                transport=client,
                checkpoint_dir=run_dir / "checkpoints",
            )
            spawn(f"r{robot}", "robot", robot_options)
        if host.router and not host.arenas and not host.robots:
            # Arena 0 is the last to leave: it waits for every arena's log.
            watcher = client.model_copy(update={"identity": "launcher"})
            serve_until_gone(watcher, keys.alive(plan.run, "arena-0"), supervisor)
        code = supervise_host(supervisor)
    if 0 in host.arenas:
        write_summary(plan, run_dir, supervisor)
    return code


def write_summary(plan: PopulationPlan, run_dir: Path, supervisor: Supervisor) -> None:
    rounds = arena_rounds(run_dir, plan.population)
    if not rounds:
        return
    result = replayed(plan.population, rounds)
    counters = run_dir / "arena-0-counters.json"
    if counters.exists():
        result.wall_seconds = float(json.loads(counters.read_text()).get("play_seconds", 0.0))
    every_round = len(rounds) == plan.population.rounds
    summary = result.summary().model_copy(
        update={"outcome": outcome(supervisor.how(), every_round)}
    )
    (run_dir / "summary.json").write_text(summary.model_dump_json(indent=1), encoding="utf-8")
