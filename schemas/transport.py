"""How a process reaches the bus: the flags every program shares."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Endpoint = str


class TransportSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["peer", "client", "router"] = "peer"
    connect: tuple[Endpoint, ...] = ()
    listen: tuple[Endpoint, ...] = ()
    config: Path | None = None
    #: Transport lease: how long a silent peer is still believed present.
    lease_ms: int = Field(default=10_000, ge=500)
    #: A `talkbots secure init` folder: mutual TLS with this process's certificate (and, for a
    #: router, the folder's access control).
    credentials: Path | None = None
    #: Whose certificate this process presents: its id (world, leader, f1, router, ...).
    identity: str | None = None
    #: How long a client keeps trying to reach its router before opening fails.
    connect_timeout_ms: int = Field(default=60_000, ge=100)
