"""The commands that start troupe processes: `robot`, `world`, and the distributed `run`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from bus.keys import is_valid_chunk
from bus.transport import transport_from_flags, transport_options
from schemas.settings import GameSettings


def check_name(value: str, flag: str) -> str:
    if not is_valid_chunk(value):
        raise click.BadParameter("must be 1-64 characters of A-Z a-z 0-9 _ . -", param_hint=flag)
    return value


def run_distributed(
    settings: GameSettings,
    *,
    json_path: Path | None,
    runs_dir: Path,
    run_id: str | None,
    pace_hz: float | None,
    action_timeout: float,
    dashboard: str = "none",
    dashboard_url: str | None = None,
    topology: str = "peer",
    secure: Path | None = None,
    restart_policy: str = "on-failure",
) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from deploy import launch
    from deploy.trace import print_run

    if run_id is not None:
        check_name(run_id, "--run-id")
    console = Console(stderr=True)
    troupe = launch.start_troupe(
        settings,
        runs_dir=runs_dir,
        run_id=run_id,
        pace_hz=pace_hz,
        action_timeout_secs=action_timeout,
        dashboard=dashboard,
        dashboard_url=dashboard_url,
        topology=topology,
        secure=secure,
    )
    console.print(
        f"run {troupe.run_id}: world and {settings.robots} robot processes "
        f"(logs in {troupe.run_dir})"
    )
    if dashboard == "web":
        url = launch.dashboard_url(troupe)
        console.print(f"dashboard: {url}" if url else "dashboard: no viewer URL (see its log)")
    with Progress(console=console, transient=True) as progress:
        bar = progress.add_task("iterations", total=settings.iterations)
        launch.supervise(
            troupe,
            on_progress=lambda n: progress.update(bar, completed=n),
            keep_serving=dashboard == "web",
            restart_policy=restart_policy,
        )
    summary = launch.finish_summary(troupe)
    records = launch.read_records(troupe.run_dir)
    if records and summary.get("lexicon") is not None:
        print_run(
            Console(width=max(Console().width, 120)),
            settings,
            records,
            convergence=summary.get("convergence_iteration"),
            relearning=summary.get("relearning_iterations"),
            lexicon=summary["lexicon"],
        )
    rate = summary.get("iterations_per_second")
    console.print(
        f"{len(records)} iterations"
        + (f" at {rate:,.0f} iterations/s" if rate else "")
        + f"; summary in {troupe.run_dir / 'summary.json'}"
    )
    if troupe.failure:
        console.print(f"stopped: {troupe.failure}")
    if dashboard == "save":
        console.print(f"dashboard: `rerun {troupe.run_dir / 'run.rrd'}` opens the recording")
    if json_path is not None:
        launch.write_run_json(json_path, summary, records)
    return launch.exit_code(troupe)


@click.command()
@click.option("--id", "robot_id", required=True, help="leader, f1, f2, ...")
@click.option("--role", type=click.Choice(["leader", "follower"]), required=True)
@click.option("--run", "run_id", required=True)
@click.option("--start-timeout", type=click.FloatRange(min=0.1), default=60.0, show_default=True)
@click.option(
    "--snapshot-every",
    type=click.IntRange(min=0),
    default=10,
    show_default=True,
    help="Publish the learner table every N iterations, at most 5 times a second (0: only "
    "at the end).",
)
@click.option(
    "--checkpoint-dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=None,
    help="Checkpoint the tables here, and take them up from here when restarted.",
)
@click.option(
    "--checkpoint-every",
    type=click.IntRange(min=1),
    default=10,
    show_default=True,
    help="Checkpoint every N iterations.",
)
@click.option(
    "--checkpoint-min-secs",
    type=click.FloatRange(min=0.0),
    default=0.5,
    show_default=True,
    help="... and no more often than this.",
)
@transport_options
@click.pass_context
def robot(
    context: click.Context,
    /,
    robot_id: str,
    role: str,
    run_id: str,
    start_timeout: float,
    snapshot_every: int,
    checkpoint_dir: Path | None,
    checkpoint_every: int,
    checkpoint_min_secs: float,
    **flags: Any,
) -> None:
    """One robot process: learner, sensor and radio modules on the bus."""
    from agents.node import robot_index
    from deploy.processes import robot_main

    check_name(run_id, "--run")
    check_name(robot_id, "--id")
    try:
        index = robot_index(robot_id)
    except ValueError as error:
        raise click.BadParameter(str(error), param_hint="--id") from error
    if (index == 0) != (role == "leader"):
        raise click.BadParameter(f"robot {robot_id} cannot be a {role}", param_hint="--role")
    context.exit(
        robot_main(
            robot_id=robot_id,
            role="leader" if index == 0 else "follower",
            run=run_id,
            transport=transport_from_flags(flags, identity=robot_id),
            start_timeout_secs=start_timeout,
            snapshot_every=snapshot_every,
            checkpoint_dir=checkpoint_dir,
            checkpoint_every=checkpoint_every,
            checkpoint_min_secs=checkpoint_min_secs,
        )
    )


@click.command()
@click.option("--run", "run_id", required=True)
@click.option(
    "--settings",
    "settings_path",
    type=click.Path(path_type=Path, exists=True, dir_okay=False),
    required=True,
    help="GameSettings as JSON (talkbots run writes it).",
)
@click.option(
    "--runs-dir", type=click.Path(path_type=Path), default=Path("runs"), show_default=True
)
@click.option("--action-timeout", type=click.FloatRange(min=0.01), default=10.0, show_default=True)
@click.option("--start-timeout", type=click.FloatRange(min=0.1), default=60.0, show_default=True)
@click.option("--pace", "pace_hz", type=click.FloatRange(min=0, min_open=True), default=None)
@click.option(
    "--observers",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Dashboards to wait for before the first iteration.",
)
@click.option(
    "--absent",
    type=click.Choice(["pause", "go-on"]),
    default="pause",
    show_default=True,
    help="While a robot is gone: start no iteration until it is back, or play on without it.",
)
@click.option(
    "--absent-timeout",
    type=click.FloatRange(min=0),
    default=60.0,
    show_default=True,
    help="Seconds to pause for a gone robot before going on without it.",
)
@click.option(
    "--resume",
    is_flag=True,
    help="Take the run up after the last iteration in its log (a restarted world).",
)
@transport_options
@click.pass_context
def world(
    context: click.Context,
    /,
    run_id: str,
    settings_path: Path,
    runs_dir: Path,
    action_timeout: float,
    start_timeout: float,
    pace_hz: float | None,
    observers: int,
    absent: str,
    absent_timeout: float,
    resume: bool,
    **flags: Any,
) -> None:
    """The world process: iteration clock, physics, reinforcement, the run's log."""
    from pydantic import ValidationError

    from deploy.processes import world_main
    from deploy.settings_cli import SettingsError, describe_validation_error

    check_name(run_id, "--run")
    try:
        settings = GameSettings.model_validate_json(settings_path.read_bytes())
    except ValidationError as error:
        raise SettingsError(f"{settings_path}: {describe_validation_error(error)}") from error
    context.exit(
        world_main(
            settings=settings,
            run=run_id,
            run_dir=runs_dir / run_id,
            transport=transport_from_flags(flags, identity="world"),
            action_timeout_secs=action_timeout,
            start_timeout_secs=start_timeout,
            pace_hz=pace_hz,
            observers=observers,
            absent=absent,
            absent_timeout_secs=absent_timeout,
            resume=resume,
        )
    )


@click.command()
@click.option("--run", "run_id", required=True)
@click.option(
    "--settings",
    "settings_path",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="The run's settings.json (default: RUNS_DIR/RUN/settings.json).",
)
@click.option(
    "--runs-dir", type=click.Path(path_type=Path), default=Path("runs"), show_default=True
)
@click.option(
    "--save",
    "save_path",
    type=click.Path(path_type=Path),
    default=None,
    help="Write the recording to this .rrd file.",
)
@click.option("--spawn", is_flag=True, help="Open the native rerun viewer.")
@click.option("--web", is_flag=True, help="Serve the web viewer on 127.0.0.1 and print its URL.")
@click.option("--url", default=None, help="Send to a running viewer (rerun+http://...).")
@click.option("--web-port", type=int, default=None)
@click.option("--grpc-port", type=int, default=None)
@transport_options
@click.pass_context
def dashboard(
    context: click.Context,
    /,
    run_id: str,
    settings_path: Path | None,
    runs_dir: Path,
    save_path: Path | None,
    spawn: bool,
    web: bool,
    url: str | None,
    web_port: int | None,
    grpc_port: int | None,
    **flags: Any,
) -> None:
    """Watch a run on the bus and show it in rerun, live."""
    import threading

    from deploy.dashboard import dashboard_main
    from deploy.launch import free_port
    from deploy.processes import on_signals
    from deploy.settings_cli import SettingsError

    check_name(run_id, "--run")
    chosen = [
        m for m, on in (("save", save_path), ("spawn", spawn), ("web", web), ("url", url)) if on
    ]
    if len(chosen) != 1:
        raise click.UsageError("give exactly one of --save PATH, --spawn, --web, --url URL")
    path = settings_path or runs_dir / run_id / "settings.json"
    try:
        settings = GameSettings.model_validate_json(path.read_bytes())
    except OSError as error:
        raise SettingsError(f"{path}: cannot read the run's settings ({error.strerror})") from error
    stop = threading.Event()
    on_signals(stop.set)
    context.exit(
        dashboard_main(
            run=run_id,
            settings=settings,
            transport=transport_from_flags(flags, identity="dashboard"),
            mode=chosen[0],
            save_path=None if save_path is None else str(save_path),
            url=url,
            web_port=web_port or free_port(),
            grpc_port=grpc_port or free_port(),
            stop=stop,
        )
    )


@click.command()
@transport_options
@click.pass_context
def router(context: click.Context, /, **flags: Any) -> None:
    """A zenoh router (a Python session in router mode; no separate binary): robots and worlds
    on other machines connect to it as clients or peers. Runs until Ctrl-C."""
    import threading

    from bus.session import ZenohBus
    from deploy.processes import on_signals

    transport = transport_from_flags(flags, identity="router", mode="router")
    if not transport.listen:
        raise click.UsageError("give --listen ENDPOINT, e.g. --listen tcp/0.0.0.0:7447")
    stop = threading.Event()
    on_signals(stop.set)
    with ZenohBus(transport):
        click.echo(f"router listening on {', '.join(transport.listen)}", err=True)
        stop.wait()
    context.exit(0)


@click.command()
@click.argument("plan_path", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--host", "host_name", default=None, help="This machine's name in the plan.")
@click.option(
    "--ssh",
    "over_ssh",
    is_flag=True,
    help="Start every host's share: over ssh where the plan names an ssh target, else here.",
)
@click.option(
    "--ssh-option",
    "ssh_options",
    multiple=True,
    metavar="KEY=VALUE",
    help="Passed to ssh as -o KEY=VALUE (repeatable), e.g. IdentityFile=~/.ssh/troupe.",
)
@click.option(
    "--runs-dir", type=click.Path(path_type=Path), default=Path("runs"), show_default=True
)
@click.option(
    "--presence-timeout",
    type=click.FloatRange(min=1),
    default=120.0,
    show_default=True,
    help="Seconds to wait for the whole troupe.",
)
@click.option(
    "--secure",
    type=click.Path(path_type=Path, exists=True, file_okay=False),
    default=None,
    metavar="DIR",
    help="Mutual TLS with this host's certificates from DIR (talkbots secure init).",
)
@click.pass_context
def launch(
    context: click.Context,
    /,
    plan_path: Path,
    host_name: str | None,
    over_ssh: bool,
    ssh_options: tuple[str, ...],
    runs_dir: Path,
    presence_timeout: float,
    secure: Path | None,
) -> None:
    """Start this host's share of the troupe a plan describes (--host NAME) and wait until all
    are present, or every host's share (--ssh)."""
    import threading

    from deploy.plan_launch import (
        check_secure_plan,
        serve_until_world_leaves,
        start_host,
        supervise_host,
        wait_for_troupe,
    )
    from deploy.processes import on_signals
    from deploy.settings_cli import SettingsError
    from schemas.plan import load_plan

    if (host_name is None) == (not over_ssh):
        raise SettingsError("launch: give either --host NAME or --ssh")
    try:
        plan = load_plan(plan_path)
        if secure is not None:
            check_secure_plan(plan)
            secure = secure.resolve()
        if over_ssh:
            from deploy.ssh_launch import launch_everywhere

            context.exit(
                launch_everywhere(
                    plan, plan_path, runs_dir=runs_dir, secure=secure, ssh_options=ssh_options
                )
            )
        assert host_name is not None
        host = plan.host(host_name)
    except ValueError as error:
        raise SettingsError(str(error)) from error
    troupe = start_host(plan, host, runs_dir=runs_dir, log_level="INFO", secure=secure)
    shares = ", ".join(c.name for c in troupe.children) or "nothing"
    click.echo(f"{host.name}: started {shares} for run {plan.run}", err=True)
    if host.router and not host.world and not host.robots:
        stop = threading.Event()
        on_signals(stop.set)
        serve_until_world_leaves(plan, host, stop=stop, secure=secure)
        click.echo(f"{host.name}: the run is over; stopping the router", err=True)
        context.exit(supervise_host(troupe))
    missing = wait_for_troupe(plan, host, troupe, timeout_secs=presence_timeout, secure=secure)
    if missing is None:
        click.echo(f"{host.name}: this host's share ended before the troupe was seen", err=True)
    elif missing:
        click.echo(f"{host.name}: troupe incomplete, missing {', '.join(missing)}", err=True)
    else:
        click.echo(f"{host.name}: the whole troupe is present", err=True)
    context.exit(supervise_host(troupe))
