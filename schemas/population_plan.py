"""Launch plans of a population: which host runs the router, which arenas and which robots
(`talkbots launch PLAN --host NAME`, as for a troupe; a plan with a [population] table)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Self

from pydantic import BaseModel, Field, ValidationError, model_validator

from schemas.base import CLOSED
from schemas.names import NAME_PATTERN
from schemas.plan import Host, LaunchPlan, load_plan
from schemas.population import PopulationSettings
from schemas.toml_files import read_toml, refusal


class PopulationHost(Host):
    """A host of a population's plan: the router listens where `listen` says, the other hosts'
    processes reach it where their `connect` says."""

    arenas: tuple[int, ...] = ()
    #: Robots by index (r0 is 0).
    robots: tuple[int, ...] = ()


class PopulationPlan(BaseModel):
    model_config = CLOSED

    run: str = Field(pattern=NAME_PATTERN)
    population: PopulationSettings
    hosts: tuple[PopulationHost, ...]
    pace: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _one_population(self) -> Self:
        routers = [h.name for h in self.hosts if h.router]
        if len(routers) != 1:
            raise ValueError("a population's plan has one host with router = true")
        for what, wanted in (
            ("arena", range(self.population.arenas)),
            ("robot", range(self.population.robots)),
        ):
            placed: dict[int, str] = {}
            for host in self.hosts:
                for number in host.arenas if what == "arena" else host.robots:
                    if number not in wanted:
                        raise ValueError(
                            f"host {host.name!r} runs {what} {number}, which is not one"
                        )
                    if number in placed:
                        raise ValueError(
                            f"{what} {number} is on both {placed[number]!r} and {host.name!r}"
                        )
                    placed[number] = host.name
            missing = [n for n in wanted if n not in placed]
            if missing:
                raise ValueError(f"no host runs {what}(s) {', '.join(map(str, missing))}")
        for host in self.hosts:
            if host.router and not host.listen:
                raise ValueError(f"host {host.name!r} runs the router: give it listen endpoints")
            if not host.router and not host.connect:
                raise ValueError(f"host {host.name!r} needs connect endpoints (the router's)")
        return self

    def host(self, name: str) -> PopulationHost:
        for host in self.hosts:
            if host.name == name:
                return host
        raise ValueError(
            f"plan has no host {name!r} (hosts: {', '.join(h.name for h in self.hosts)})"
        )


def population_plan(document: dict[str, Any], path: Path) -> PopulationPlan:
    """A plan document with a [population] table; ValueError in one line if it is bad."""
    try:
        population = PopulationSettings.model_validate(document.pop("population"), strict=False)
        return PopulationPlan.model_validate({**document, "population": population})
    except ValidationError as error:
        raise refusal(error, "plan", path) from error


def load_any_plan(path: Path) -> LaunchPlan | PopulationPlan:
    """A troupe's plan, or, with a [population] table, a population's."""
    document = read_toml(path, "plan")
    if "population" in document:
        return population_plan(document, path)
    return load_plan(path)
