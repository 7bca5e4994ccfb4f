"""Launch plans: which host runs which processes of one troupe, and how they reach each other."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, Field, ValidationError, model_validator

from schemas.base import CLOSED
from schemas.names import NAME_PATTERN
from schemas.settings import GameSettings
from schemas.toml_files import read_toml, refusal

Name = str


class Host(BaseModel):
    """What every plan says of a host: its name, how it is reached, whether it runs the
    router."""

    model_config = CLOSED

    name: str = Field(pattern=NAME_PATTERN)
    #: Where this host listens (its router, or its world in peer mode).
    listen: tuple[str, ...] = ()
    #: Where this host's processes connect.
    connect: tuple[str, ...] = ()
    #: `talkbots launch PLAN --ssh` reaches this host as `ssh SSH` (user@host)...
    ssh: str | None = None
    #: ... and runs talkbots there with this shell command (the plan, and any --secure folder,
    #: must be at the same paths on that host).
    command: str = "talkbots"
    router: bool = False


class HostPlan(Host):
    world: bool = False
    dashboard: bool = False
    robots: tuple[str, ...] = ()


class LaunchPlan(BaseModel):
    model_config = CLOSED

    run: str = Field(pattern=NAME_PATTERN)
    game: GameSettings
    hosts: tuple[HostPlan, ...]
    #: Cap the world's iteration rate (Hz), as `talkbots run --pace`.
    pace: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one_troupe(self) -> LaunchPlan:
        names = [h.name for h in self.hosts]
        for name in names:
            if names.count(name) > 1:
                raise ValueError(f"host {name!r} is named twice")
        worlds = [h.name for h in self.hosts if h.world]
        if not worlds:
            raise ValueError("no host runs the world (set world = true on one)")
        if len(worlds) > 1:
            raise ValueError(f"hosts {', '.join(worlds)} all run a world; one troupe has one")
        expected = self.game.robot_ids
        placed: dict[str, str] = {}
        for host in self.hosts:
            for robot in host.robots:
                if robot not in expected:
                    raise ValueError(
                        f"host {host.name!r} runs robot {robot!r}, which a troupe of "
                        f"{self.game.robots} does not have ({', '.join(expected)})"
                    )
                if robot in placed:
                    raise ValueError(
                        f"robot {robot!r} is on both {placed[robot]!r} and {host.name!r}"
                    )
                placed[robot] = host.name
        missing = [r for r in expected if r not in placed]
        if missing:
            raise ValueError(f"no host runs robot(s) {', '.join(missing)}")
        for host in self.hosts:
            if (host.router or host.world) and not (host.listen or host.connect):
                raise ValueError(f"host {host.name!r} needs listen or connect endpoints")
        return self

    def host(self, name: str) -> HostPlan:
        for host in self.hosts:
            if host.name == name:
                return host
        raise ValueError(
            f"plan has no host {name!r} (hosts: {', '.join(h.name for h in self.hosts)})"
        )


def load_plan(path: Path) -> LaunchPlan:
    """Read a plan from TOML; a bad plan raises ValueError with one line naming the problem."""
    document = read_toml(path, "plan")
    try:
        game = document.pop("game", {})
        return LaunchPlan.model_validate(
            {
                **document,
                "game": GameSettings.model_validate(game, strict=False),
            }
        )
    except ValidationError as error:
        raise refusal(error, "plan", path) from error
