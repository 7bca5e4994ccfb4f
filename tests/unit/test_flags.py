"""Flags declared once on the models: a child's argv rebuilds its options exactly, and every
command that takes --seed plays that seed."""

import json

from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.process import robot
from deploy.cli import main
from schemas.command_line import from_flags
from schemas.flags import to_argv
from schemas.processes import RobotOptions, WorldOptions
from schemas.transport import TransportSettings
from world.process import world

names = st.from_regex(r"[A-Za-z0-9_.-]{1,12}", fullmatch=True)
endpoints = st.lists(st.from_regex(r"tcp/127\.0\.0\.1:[0-9]{1,5}", fullmatch=True), max_size=2)
transports = st.builds(
    TransportSettings,
    mode=st.sampled_from(["peer", "client"]),
    connect=endpoints.map(tuple),
    listen=endpoints.map(tuple),
)


def parsed(command, argv):
    """What the command's own parser makes of argv, as its options model."""
    context = command.make_context(command.name, list(argv))
    return dict(context.params)


@settings(max_examples=50, deadline=None)
@given(
    robot_id=st.sampled_from(["leader", "f1", "f7"]),
    run=names,
    snapshot_every=st.integers(0, 1000),
    checkpoint_min_secs=st.floats(0, 100, allow_nan=False),
    transport=transports,
)
def test_a_robots_argv_rebuilds_its_options(
    robot_id, run, snapshot_every, checkpoint_min_secs, transport
):
    options = RobotOptions(
        robot_id=robot_id,
        role="leader" if robot_id == "leader" else "follower",
        run=run,
        snapshot_every=snapshot_every,
        checkpoint_min_secs=checkpoint_min_secs,
        transport=transport,
    )
    assert from_flags(RobotOptions, parsed(robot, to_argv(options))) == options


@settings(max_examples=50, deadline=None)
@given(
    run=names,
    pace_hz=st.none() | st.floats(0.01, 1e4, allow_nan=False),
    absent=st.sampled_from(["pause", "go-on"]),
    resume=st.booleans(),
    transport=transports,
)
def test_a_worlds_argv_rebuilds_its_options(
    tmp_path_factory, run, pace_hz, absent, resume, transport
):
    settings_path = tmp_path_factory.mktemp("world") / "settings.json"
    settings_path.write_text("{}")
    options = WorldOptions(
        run=run,
        settings_path=settings_path,
        pace_hz=pace_hz,
        absent=absent,
        resume=resume,
        transport=transport,
    )
    assert from_flags(WorldOptions, parsed(world, to_argv(options))) == options


def test_a_typo_in_a_choice_is_refused_not_taken_for_the_default(tmp_path):
    settings = tmp_path / "settings.json"
    settings.write_text("{}")
    argv = ["world", "--run", "r", "--settings", str(settings), "--absent", "go"]
    result = CliRunner().invoke(main, argv)
    assert result.exit_code == 2 and "'go' is not one of 'pause', 'go-on'" in result.output


def test_run_plays_the_seed_it_is_given(tmp_path):
    out = tmp_path / "run.json"
    result = CliRunner().invoke(
        main, ["run", "--in-process", "--seed", "3", "--iterations", "5", "--json", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["settings"]["seed"] == 3


def test_sweep_starts_at_the_seed_it_is_given(tmp_path):
    out = tmp_path / "sweep.json"
    argv = ["sweep", "--seed", "10", "--seeds", "4", "--iterations", "50", "--json", str(out)]
    result = CliRunner().invoke(main, argv)
    assert result.exit_code == 0, result.output
    assert [s["seed"] for s in json.loads(out.read_text())["per_seed"]] == [10, 11, 12, 13]


def test_soak_and_sweep_default_to_seed_0_and_run_to_seed_7():
    for command, seed in (("soak", 0), ("sweep", 0), ("run", 7)):
        result = CliRunner().invoke(main, [command, "--help"])
        assert f"every random choice. [default: {seed}]" in " ".join(result.output.split())
