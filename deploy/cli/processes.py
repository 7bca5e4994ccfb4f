"""The commands that start a troupe's other processes (`dashboard`, `router`), one host's or
every host's share of a plan (`launch`), and its credentials (`secure init`)."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import click

from bus.lifecycle import on_signals
from schemas.command_line import FlagError, from_flags, model_options
from schemas.processes import DashboardOptions, LaunchOptions, RouterOptions, process_options


@click.command()
@model_options(DashboardOptions)
@click.pass_context
def dashboard(context: click.Context, /, **flags: Any) -> None:
    """Watch a run on the bus and show it in rerun, live; or, with --run-dir, draw a finished
    run from its folder (into RUN_DIR/run.rrd unless --web, --spawn, --url or --save)."""
    from bus.transport import free_port
    from deploy.watch.viewer import Sink, dashboard_main, replay_main
    from world.process import read_settings

    options = process_options(DashboardOptions, flags, identity="dashboard")
    folder_of_population = options.run_dir is not None and (
        (options.run_dir / "population.json").exists()
    )
    population = options.population or folder_of_population
    settings = None if population else read_settings(options.settings_file)
    stop = threading.Event()
    on_signals(stop.set)
    recording = options.recording_path
    sink = Sink(
        mode=options.mode,
        save_path=None if recording is None else str(recording),
        url=options.url,
        web_port=options.web_port or free_port(),
        grpc_port=options.grpc_port or free_port(),
    )
    if options.run_dir is not None:
        try:
            code = replay_main(run_dir=options.run_dir, settings=settings, sink=sink, stop=stop)
        except (OSError, ValueError) as error:
            raise FlagError(f"dashboard: {options.run_dir}: {error}") from error
        context.exit(code)
    assert options.run is not None
    run, transport = options.run, options.transport
    if settings is None:
        from deploy.watch.population_live import population_dashboard_main
        from world.arena_process import read_population

        watched = read_population(options.settings_file)
        main = population_dashboard_main(
            run=run, settings=watched, transport=transport, sink=sink, stop=stop
        )
    else:
        main = dashboard_main(run=run, settings=settings, transport=transport, sink=sink, stop=stop)
    context.exit(main)


@click.command()
@model_options(RouterOptions)
@click.pass_context
def router(context: click.Context, /, **flags: Any) -> None:
    """A zenoh router (a Python session in router mode; no separate binary): robots and worlds
    on other machines connect to it as clients or peers. Runs until Ctrl-C."""
    from bus.session import ZenohBus

    flags["transport__mode"] = "router"  # --mode is a transport flag; a router is one
    options = process_options(RouterOptions, flags, identity="router")
    stop = threading.Event()
    on_signals(stop.set)
    with ZenohBus(options.transport):
        click.echo(f"router listening on {', '.join(options.transport.listen)}", err=True)
        stop.wait()
    context.exit(0)


@click.command()
@click.argument("plan_path", type=click.Path(path_type=Path, dir_okay=False))
@model_options(LaunchOptions)
@click.pass_context
def launch(context: click.Context, /, plan_path: Path, **flags: Any) -> None:
    """Start this host's share of the troupe a plan describes (--host NAME) and wait until all
    are present, or every host's share (--ssh)."""
    from deploy.launch.plan import (
        check_secure_plan,
        serve_until_world_leaves,
        share_played,
        start_host,
        supervise_host,
        wait_for_troupe,
    )
    from deploy.launch.population_plan import launch_population_host
    from deploy.launch.supervisor import Supervisor
    from schemas.population_plan import PopulationPlan, load_any_plan

    options = from_flags(LaunchOptions, flags)
    host_name, runs_dir, secure = options.host_name, options.runs_dir, options.secure
    try:
        any_plan = load_any_plan(plan_path)
        if isinstance(any_plan, PopulationPlan):
            if options.over_ssh:
                from deploy.launch.ssh import launch_everywhere

                context.exit(
                    launch_everywhere(
                        any_plan, plan_path, options.model_copy(update={"secure": secure})
                    )
                )
            assert host_name is not None
            population_host = any_plan.host(host_name)
            resolved = None if secure is None else secure.resolve()
            context.exit(
                launch_population_host(
                    any_plan, population_host, runs_dir=runs_dir, secure=resolved
                )
            )
        plan = any_plan
        if secure is not None:
            check_secure_plan(plan)
            secure = secure.resolve()
        if options.over_ssh:
            from deploy.launch.ssh import launch_everywhere

            context.exit(
                launch_everywhere(plan, plan_path, options.model_copy(update={"secure": secure}))
            )
        assert host_name is not None
        host = plan.host(host_name)
    except ValueError as error:
        raise FlagError(str(error)) from error
    with Supervisor(runs_dir / plan.run, who=f"launch {host.name}") as supervisor:
        started = start_host(
            plan, host, supervisor, runs_dir=runs_dir, log_level="INFO", secure=secure
        )
        shares = ", ".join(c.name for c in started) or "nothing"
        click.echo(f"{host.name}: started {shares} for run {plan.run}", err=True)
        if host.router and not host.world and not host.robots:
            serve_until_world_leaves(plan, host, supervisor, secure=secure)
            click.echo(f"{host.name}: the run is over; stopping the router", err=True)
            context.exit(supervise_host(supervisor))
        missing = wait_for_troupe(
            plan, host, supervisor, timeout_secs=options.presence_timeout_secs, secure=secure
        )
        if missing is None and share_played(supervisor):
            click.echo(
                f"{host.name}: the whole troupe was present: this host's share played the run "
                "to its end before the launcher's watcher met the bus",
                err=True,
            )
        elif missing is None:
            click.echo(f"{host.name}: this host's share ended before the troupe was seen", err=True)
        elif missing:
            click.echo(f"{host.name}: troupe incomplete, missing {', '.join(missing)}", err=True)
        else:
            click.echo(f"{host.name}: the whole troupe is present", err=True)
        code = supervise_host(supervisor)
    context.exit(code)


@click.group()
def secure() -> None:
    """Credentials for a secure troupe: mutual TLS and the router's access control."""


@secure.command("init")
@click.argument("directory", type=click.Path(path_type=Path, file_okay=False))
@click.option("--robots", type=click.IntRange(2, 4096), default=3, show_default=True)
@click.option(
    "--router-host",
    "router_hosts",
    multiple=True,
    metavar="HOST",
    help="A name or address clients reach the router at (repeatable; localhost and "
    "127.0.0.1 always).",
)
@click.option(
    "--arenas",
    type=click.IntRange(1, 256),
    default=None,
    help="For a population of --robots robots in this many arenas (talkbots population).",
)
def secure_init(
    directory: Path, robots: int, router_hosts: tuple[str, ...], arenas: int | None
) -> None:
    """Make a CA, a certificate per process (common name = its id) and an access control
    config in which only the world publishes world keys and each robot only its own (a
    population's: each arena its own keys, each robot its own)."""
    from deploy.rigs.population_secure import init_population_credentials
    from deploy.rigs.secure import init_credentials

    try:
        if arenas is None:
            ids = init_credentials(directory, robots=robots, router_hosts=router_hosts)
        else:
            ids = init_population_credentials(
                directory, robots=robots, arenas=arenas, router_hosts=router_hosts
            )
    except (ValueError, OSError) as error:
        raise FlagError(str(error)) from error
    click.echo(f"wrote a CA and certificates for {', '.join(ids)} to {directory}")
    click.echo("keys are readable by their owner only; give each host only its own .key")
