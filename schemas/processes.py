"""The options of each process of a troupe, one model each: its flags, the argv a launcher
starts it with and the values its main is built from all come from here."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal, Self, TypeVar

from pydantic import BaseModel, Field, model_validator

from schemas.base import CLOSED
from schemas.command_line import FlagError, from_flags
from schemas.flags import Flag, secure_flag, to_argv
from schemas.messages import Name
from schemas.names import LEADER_ID, robot_index
from schemas.runfiles import RunFolder
from schemas.transport import CredentialsError, TransportSettings, check_secure

Role = Literal["leader", "follower"]
#: While a robot is gone: start no iteration until it is back, or play on without it.
Absent = Literal["pause", "go-on"]


ActionTimeout = Annotated[
    float,
    Field(ge=0.01),
    Flag("--action-timeout", help="Seconds the world waits for each robot's action."),
]
Pace = Annotated[
    float | None,
    Field(gt=0),
    Flag("--pace", help="Cap the iteration rate (Hz), so a person can watch."),
]
RUN_FLAG = Flag("--run", help="The run's id.")
#: Where runs keep their folders, unless told.
RUNS_DIR = Path("runs")
RunsDir = Annotated[Path, Flag(path={"file_okay": False}, help="The folder of run folders.")]


class ProcessOptions(BaseModel):
    model_config = CLOSED

    transport: TransportSettings = TransportSettings()

    def presenting(self, identity: str) -> Self:
        """These options with the transport showing `identity`'s certificate under --secure;
        a CredentialsError says, in one line, why that cannot be."""
        transport = self.transport.model_copy(update={"identity": identity})
        check_secure(transport)
        return self.model_copy(update={"transport": transport})


Options = TypeVar("Options", bound=ProcessOptions)


def process_options(
    model: type[Options], flags: dict[str, Any], *, identity: str | Callable[[Options], str]
) -> Options:
    """A command's flags as its process's options, presenting `identity` (a name, or the
    options' own, a robot's id); a refusal is a one-line FlagError."""
    options = from_flags(model, flags)
    try:
        return options.presenting(identity if isinstance(identity, str) else identity(options))
    except CredentialsError as error:
        raise FlagError(str(error)) from error


class RobotOptions(ProcessOptions):
    """`talkbots robot`: one robot process."""

    robot_id: Annotated[
        Name, Flag("--id", help="leader, f1, f2, ... (or an id of the settings' roster)")
    ]
    role: Annotated[Role, Flag(help="The robot's role: the leader is robot 0.")]
    leader_id: Annotated[
        Name,
        Flag(
            "--leader-id",
            help="A follower: the id of the leader it hears (the settings' roster's first).",
        ),
    ] = LEADER_ID
    run: Annotated[Name, RUN_FLAG]
    start_timeout_secs: Annotated[
        float, Field(ge=0.1), Flag("--start-timeout", help="Seconds to wait for the start.")
    ] = 60.0
    snapshot_every: Annotated[
        int,
        Field(ge=0),
        Flag(
            help="Publish the learner table every N iterations, at most once a second "
            "(0: only at the end)."
        ),
    ] = 10
    checkpoint_dir: Annotated[
        Path | None,
        Flag(
            path={"file_okay": False},
            help="Checkpoint the tables here, and take them up from here when restarted.",
        ),
    ] = None
    checkpoint_every: Annotated[int, Field(ge=1), Flag(help="Checkpoint every N iterations.")] = 10
    #: As a population robot's. A checkpoint holds the GIL for its archive (about 0.25 ms
    #: warm): twice a second, 32 robots put one in most iterations, which doubled p99 there
    #: (docs/benchmarks.md); a fast troupe would otherwise spend more on its checkpoints than
    #: on learning (a tenth of a robot's CPU at 400 iterations/s).
    checkpoint_min_secs: Annotated[
        float, Field(ge=0.0), Flag(help="... and no more often than this (seconds).")
    ] = 5.0

    @model_validator(mode="after")
    def _role_fits_id(self) -> Self:
        """The default ids say their index; a roster's are checked at the start."""
        index = self.index
        if index is not None and (index == 0) != (self.role == "leader"):
            raise ValueError(f"role: robot {self.robot_id} cannot be a {self.role}")
        return self

    @property
    def index(self) -> int | None:
        """The robot's index by its id (leader 0, f1 1, ...); None for another id."""
        try:
            return robot_index(self.robot_id)
        except ValueError:
            return None


class WorldOptions(ProcessOptions):
    """`talkbots world`: the world process."""

    run: Annotated[Name, RUN_FLAG]
    settings_path: Annotated[
        Path,
        Flag(
            "--settings",
            path={"exists": True, "dir_okay": False},
            help="GameSettings as JSON (talkbots run writes it).",
        ),
    ]
    runs_dir: RunsDir = RUNS_DIR
    endpoint_file: Annotated[
        Path | None,
        Flag(
            path={"dir_okay": False},
            help="Also write the endpoint the world listens on to this file (it is printed, "
            "and written to the run folder's `endpoint`, either way).",
        ),
    ] = None
    action_timeout_secs: ActionTimeout = 10.0
    start_timeout_secs: Annotated[
        float, Field(ge=0.1), Flag("--start-timeout", help="Seconds to wait for the troupe.")
    ] = 60.0
    pace_hz: Pace = None
    observers: Annotated[
        int, Field(ge=0), Flag(help="Dashboards to wait for before the first iteration.")
    ] = 0
    absent: Annotated[
        Absent,
        Flag(
            help="While a robot is gone: start no iteration until it is back, or play on "
            "without it."
        ),
    ] = "pause"
    absent_timeout_secs: Annotated[
        float,
        Field(ge=0),
        Flag("--absent-timeout", help="Seconds to pause for a gone robot before going on."),
    ] = 60.0
    resume: Annotated[
        bool, Flag(help="Take the run up after the last iteration in its log (a restarted world).")
    ] = False

    @property
    def run_dir(self) -> Path:
        return self.runs_dir / self.run


DashboardMode = Literal["save", "spawn", "web", "url"]


class DashboardOptions(ProcessOptions):
    """`talkbots dashboard`: watch a run on the bus and show it in rerun, or build the same
    view from a finished run's folder (`--run-dir`)."""

    run: Annotated[Name | None, RUN_FLAG] = None
    run_dir: Annotated[
        Path | None,
        Flag(
            path={"file_okay": False, "exists": True},
            help="A finished run's folder: its view from the files, no bus (default sink: "
            "RUN_DIR/run.rrd).",
        ),
    ] = None
    settings_path: Annotated[
        Path | None,
        Flag(
            "--settings",
            path={"dir_okay": False},
            help="The run's settings.json (default: RUNS_DIR/RUN/settings.json).",
        ),
    ] = None
    runs_dir: RunsDir = RUNS_DIR
    save_path: Annotated[
        Path | None, Flag("--save", help="Write the recording to this .rrd file.")
    ] = None
    spawn: Annotated[bool, Flag(help="Open the native rerun viewer.")] = False
    web: Annotated[bool, Flag(help="Serve the web viewer on 127.0.0.1 and print its URL.")] = False
    url: Annotated[str | None, Flag(help="Send to a running viewer (rerun+http://...).")] = None
    web_port: Annotated[int | None, Field(ge=1, le=65535), Flag()] = None
    grpc_port: Annotated[int | None, Field(ge=1, le=65535), Flag()] = None
    population: Annotated[
        bool, Flag(help="The run is a population's (its settings: population.json).")
    ] = False

    @model_validator(mode="after")
    def _one_sink(self) -> Self:
        if (self.run is None) == (self.run_dir is None):
            raise ValueError("give --run RUN (a live run) or --run-dir DIR (a finished one)")
        if len(self.sinks) != 1:
            raise ValueError("give exactly one of --save PATH, --spawn, --web, --url URL")
        return self

    @property
    def sinks(self) -> list[DashboardMode]:
        chosen: list[tuple[DashboardMode, object]] = [
            ("save", self.save_path),
            ("spawn", self.spawn),
            ("web", self.web),
            ("url", self.url),
        ]
        given = [mode for mode, flag in chosen if flag]
        return given or (["save"] if self.run_dir is not None else [])

    @property
    def mode(self) -> DashboardMode:
        return self.sinks[0]

    @property
    def recording_path(self) -> Path | None:
        """Where a saved recording goes (a finished run's own folder unless told)."""
        if self.save_path is None and self.run_dir is not None and self.mode == "save":
            return RunFolder(self.run_dir).recording
        return self.save_path

    @property
    def settings_file(self) -> Path:
        folder = self.run_dir or self.runs_dir / str(self.run)
        if self.population:
            return self.settings_path or folder / "population.json"
        return self.settings_path or RunFolder(folder).settings


class RouterOptions(ProcessOptions):
    """`talkbots router`: a zenoh router (a Python session in router mode)."""

    @model_validator(mode="after")
    def _listens(self) -> Self:
        if not self.transport.listen:
            raise ValueError("give --listen ENDPOINT, e.g. --listen tcp/0.0.0.0:7447")
        return self


DashboardChoice = Literal["save", "spawn", "web", "none"]
Topology = Literal["auto", "peer", "router"]
#: With topology "auto", troupes up to this many robots mesh as peers, larger ones go through a
#: router. Measured (iterations/s, peer against router): 8 robots 273 / 206, 16 robots 89 / 78,
#: 32 robots 35-43 / 46-49 (and 62 against 56 MiB a robot); a full mesh of 64 robots (2,016
#: links) did not finish forming in 60 s.
PEER_MESH_MAX_ROBOTS = 16


def _world_default(name: str) -> Any:
    return WorldOptions.model_fields[name].default


class TroupeOptions(BaseModel):
    """`talkbots run` (distributed): how the launcher starts and keeps a troupe on this machine."""

    model_config = CLOSED

    runs_dir: RunsDir = RUNS_DIR
    run_id: Annotated[Name | None, Flag(help="Name of the run (default: time, seed, random).")] = (
        None
    )
    pace_hz: Pace = None
    action_timeout_secs: ActionTimeout = _world_default("action_timeout_secs")
    start_timeout_secs: float = _world_default("start_timeout_secs")
    dashboard: Annotated[
        DashboardChoice,
        Flag(help="save: runs/<id>/run.rrd; spawn: the native viewer; web: a web viewer URL."),
    ] = "none"
    dashboard_url: Annotated[str | None, Flag(help="Send the dashboard to a running viewer.")] = (
        None
    )
    topology: Annotated[
        Topology,
        Flag(
            help="peer: robots mesh with the world; router: all clients of a router child; "
            f"auto: peer up to {PEER_MESH_MAX_ROBOTS} robots, router above."
        ),
    ] = "auto"
    secure: Annotated[
        Path | None,
        secure_flag(
            "Mutual TLS and access control from DIR (talkbots secure init); implies a router."
        ),
    ] = None
    restart_policy: Annotated[
        Literal["on-failure", "never"],
        Flag(
            "--restart",
            help="A robot that dies mid-run: restart it (it takes up its checkpoint), or end "
            "the run.",
        ),
    ] = "on-failure"
    log_level: str = "INFO"

    @property
    def dashboard_mode(self) -> str:
        """How the dashboard child shows the run: a given viewer URL wins."""
        return "url" if self.dashboard_url else self.dashboard

    def through_router(self, robots: int) -> bool:
        """Whether a troupe of this many robots goes through a router child."""
        if self.secure is not None or self.topology == "router":
            return True
        return self.topology == "auto" and robots > PEER_MESH_MAX_ROBOTS


class LaunchOptions(BaseModel):
    """`talkbots launch PLAN`: one host's share of a plan (--host), or every host's (--ssh)."""

    model_config = CLOSED

    host_name: Annotated[Name | None, Flag("--host", help="This machine's name in the plan.")] = (
        None
    )
    over_ssh: Annotated[
        bool,
        Flag(
            "--ssh",
            help="Start every host's share: over ssh where the plan names an ssh target, else "
            "here.",
        ),
    ] = False
    ssh_options: Annotated[
        tuple[str, ...],
        Flag(
            "--ssh-option",
            metavar="KEY=VALUE",
            help="Passed to ssh as -o KEY=VALUE (repeatable), e.g. IdentityFile=~/.ssh/troupe.",
        ),
    ] = ()
    runs_dir: RunsDir = RUNS_DIR
    presence_timeout_secs: Annotated[
        float,
        Field(ge=1),
        Flag("--presence-timeout", help="Seconds to wait for the whole troupe."),
    ] = 120.0
    secure: Annotated[
        Path | None,
        secure_flag("Mutual TLS with this host's certificates from DIR (talkbots secure init)."),
    ] = None

    @model_validator(mode="after")
    def _one_share(self) -> Self:
        if (self.host_name is None) == (not self.over_ssh):
            raise ValueError("launch: give either --host NAME or --ssh")
        return self


def launch_argv(plan_path: Path, options: LaunchOptions) -> list[str]:
    """The talkbots arguments that start this launch elsewhere (a share, in a namespace)."""
    return ["launch", str(plan_path), *to_argv(options)]
