"""Radio fault settings: per run, with optional overrides per link (sender->receiver)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, Field, ValidationError, model_validator

from schemas.base import STRICT
from schemas.flags import Flag
from schemas.toml_files import read_toml

Probability = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
LinkName = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+->[A-Za-z0-9_.-]+$")]


def _burst(text: str) -> dict[str, float]:
    try:
        enter, leave = (float(part) for part in text.split(","))
    except ValueError as error:
        raise ValueError(f"expected ENTER,LEAVE probabilities, got {text!r}") from error
    return {"burst_enter": enter, "burst_leave": leave}


def _show_burst(faults: RadioFaults) -> str | None:
    if (faults.burst_enter, faults.burst_leave) == (0.0, 1.0):
        return None
    return f"{faults.burst_enter!r},{faults.burst_leave!r}"


class RadioFaults(BaseModel):
    """What the air does to each 4-bit packet of one link, all seeded.

    drop: independent loss. burst_enter / burst_leave: Gilbert-Elliott bursts, the chance per
    packet of entering and of leaving the bad state, where burst_drop of packets are lost.
    late: the chance a packet arrives after the word's reassembly window (lost). corrupt: the
    chance one of its bits flips. duplicate: the chance it arrives twice. reorder: the chance a
    transmission's packets arrive shuffled.
    """

    model_config = STRICT

    drop: Annotated[
        Probability, Flag("--radio-drop", help="Chance each 4-bit radio packet is lost.")
    ] = 0.0
    burst_enter: Annotated[
        Probability,
        Flag(
            "--radio-burst",
            metavar="ENTER,LEAVE",
            parse=_burst,
            show=_show_burst,
            help="Gilbert-Elliott bursts: chance per packet of entering and of leaving a burst, "
            "in which every packet is lost.",
        ),
    ] = 0.0
    burst_leave: Probability = 1.0
    burst_drop: Probability = 1.0
    late: Annotated[
        Probability,
        Flag("--radio-late", help="Chance a packet arrives after its word's reassembly window."),
    ] = 0.0
    corrupt: Annotated[
        Probability, Flag("--radio-corrupt", help="Chance one bit of a packet flips.")
    ] = 0.0
    duplicate: Annotated[
        Probability, Flag("--radio-duplicate", help="Chance a packet arrives twice.")
    ] = 0.0
    reorder: Annotated[
        Probability,
        Flag("--radio-reorder", help="Chance a transmission's packets arrive shuffled."),
    ] = 0.0

    @property
    def faultless(self) -> bool:
        return self == RadioFaults()


class RadioSettings(BaseModel):
    model_config = STRICT

    default: RadioFaults = RadioFaults()
    links: dict[LinkName, RadioFaults] = {}

    def faults(self, sender: str, receiver: str) -> RadioFaults:
        return self.links.get(f"{sender}->{receiver}", self.default)

    @model_validator(mode="after")
    def _links_are_distinct(self) -> RadioSettings:
        for name in self.links:
            sender, receiver = name.split("->")
            if sender == receiver:
                raise ValueError(f"radio link {name!r} goes from a robot to itself")
        return self


def load_radio_config(path: Path) -> RadioSettings:
    """TOML: top-level fault fields for every link, and [links."leader->f1"] tables."""
    document = read_toml(path, "radio config")
    links = document.pop("links", {})
    try:
        return RadioSettings(
            default=RadioFaults.model_validate(document, strict=False),
            links={name: RadioFaults.model_validate(f, strict=False) for name, f in links.items()},
        )
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ValueError(f"radio config {path}: {where}: {first['msg']}") from error
