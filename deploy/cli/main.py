"""`talkbots`: the command line, one group of every command."""

from __future__ import annotations

from agents.population_process import population_robot
from agents.process import robot
from deploy.cli import experiments, offline, processes
from deploy.cli.conformance import conformance
from deploy.cli.population import population
from deploy.cli.run import run
from schemas.command_line import command_group
from world.arena_process import arena
from world.process import world

main = command_group("A troupe of robots that invents its own language (Yanco & Stein).")

for command in (
    run,
    population,
    experiments.sweep,
    experiments.report,
    experiments.bench,
    experiments.bench_hosts,
    experiments.soak_command,
    offline.lexicon,
    offline.check,
    offline.schemas,
    offline.vectors,
    offline.scenarios,
    offline.learners,
    offline.settings,
    conformance,
    processes.launch,
    processes.router,
    processes.dashboard,
    processes.secure,
    robot,
    world,
    arena,
    population_robot,
):
    main.add_command(command)
