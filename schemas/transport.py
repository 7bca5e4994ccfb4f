"""How a process reaches the bus: the flags every program shares (`--mode --connect --listen
--config --secure`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, Field

from schemas.base import CLOSED
from schemas.flags import Flag, secure_flag

Endpoint = str
Mode = Literal["peer", "client", "router"]


class TransportSettings(BaseModel):
    model_config = CLOSED

    mode: Annotated[Mode, Flag(help="zenoh session mode.")] = "peer"
    connect: Annotated[
        tuple[Endpoint, ...],
        Flag(
            metavar="ENDPOINT",
            help="Endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).",
        ),
    ] = ()
    listen: Annotated[
        tuple[Endpoint, ...],
        Flag(metavar="ENDPOINT", help="Endpoint to listen on (repeatable)."),
    ] = ()
    config: Annotated[
        Path | None,
        Flag(
            path={"exists": True, "dir_okay": False},
            help="A zenoh JSON5 config file to start from.",
        ),
    ] = None
    #: A `talkbots secure init` folder: mutual TLS with this process's certificate (and, for a
    #: router, the folder's access control).
    credentials: Annotated[
        Path | None,
        secure_flag(
            "Mutual TLS with this process's certificate from DIR (talkbots secure init); a "
            "router also enforces DIR's access control."
        ),
    ] = None
    #: Transport lease: how long a silent peer is still believed present.
    lease_ms: int = Field(default=10_000, ge=500)
    #: Whose certificate this process presents: its id (world, leader, f1, router, ...).
    identity: str | None = None
    #: How long a client keeps trying to reach its router before opening fails.
    connect_timeout_ms: int = Field(default=60_000, ge=100)


class CredentialsError(ValueError):
    """--secure cannot be honoured: the message names the file or flag at fault."""


def check_secure(transport: TransportSettings) -> None:
    """Refuse, with one line, what a secure session cannot be."""
    folder = transport.credentials
    if folder is None:
        return
    if transport.mode == "peer":
        raise CredentialsError(
            "--secure: a secure process is a client of a router (--mode client --connect "
            "tls/HOST:PORT) or the router itself"
        )
    for endpoint in (*transport.connect, *transport.listen):
        if not endpoint.startswith("tls/"):
            raise CredentialsError(f"--secure: endpoint {endpoint} is not tls/HOST:PORT")
    if transport.identity is None:
        raise CredentialsError("--secure: this process has no identity to present")
    for name in ("ca.pem", f"{transport.identity}.pem", f"{transport.identity}.key"):
        if not (folder / name).is_file():
            raise CredentialsError(f"--secure {folder}: no {name} (made by talkbots secure init)")
    if transport.mode == "router" and not (folder / "acl.json5").is_file():
        raise CredentialsError(f"--secure {folder}: no acl.json5 (made by talkbots secure init)")
