"""The options of a distributed population's processes: an arena (a world of its own) and a
population robot."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import Field

from schemas.flags import Flag
from schemas.messages import Name
from schemas.processes import RUN_FLAG, RUNS_DIR, ProcessOptions, RunsDir

SETTINGS_FLAG = Flag(
    "--settings",
    path={"exists": True, "dir_okay": False},
    help="PopulationSettings as JSON (talkbots population writes it).",
)
StartTimeout = Annotated[
    float, Field(ge=0.1), Flag("--start-timeout", help="Seconds to wait for everyone.")
]


class ArenaOptions(ProcessOptions):
    """`talkbots arena`: one arena of a population."""

    run: Annotated[Name, RUN_FLAG]
    arena: Annotated[int, Field(ge=0, le=255), Flag(help="The arena's number, from 0.")]
    settings_path: Annotated[Path, SETTINGS_FLAG]
    runs_dir: RunsDir = RUNS_DIR
    action_timeout_secs: Annotated[
        float,
        Field(ge=0.01),
        Flag("--action-timeout", help="Seconds the arena waits for a round's actions."),
    ] = 10.0
    start_timeout_secs: StartTimeout = 60.0
    pace_hz: Annotated[
        float | None, Field(gt=0), Flag("--pace", help="Cap the rounds per second.")
    ] = None
    resume: Annotated[
        bool, Flag(help="Take the run up after the last round in this arena's log (restarted).")
    ] = False
    observers: Annotated[
        int,
        Field(ge=0, le=16),
        Flag(help="Dashboards to wait for; each round's log line goes to them."),
    ] = 0

    @property
    def run_dir(self) -> Path:
        return self.runs_dir / self.run


class PopulationRobotOptions(ProcessOptions):
    """`talkbots population-robot`: one robot of a population."""

    run: Annotated[Name, RUN_FLAG]
    index: Annotated[int, Field(ge=0, le=4095), Flag(help="The robot's index: robot r{index}.")]
    settings_path: Annotated[Path, SETTINGS_FLAG]
    start_timeout_secs: StartTimeout = 60.0
    checkpoint_dir: Annotated[
        Path | None,
        Flag(path={"file_okay": False}, help="Checkpoint the tables here; take them up at start."),
    ] = None
