"""Transport flags (`--mode --connect --listen --config`) and the zenoh.Config built from them."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click
import zenoh

from schemas.transport import TransportSettings

F = TypeVar("F", bound=Callable[..., Any])

#: A peer that is told nothing listens on loopback only, on a port the OS picks.
DEFAULT_PEER_LISTEN = ("tcp/127.0.0.1:0",)
CLIENT_CONNECT_TIMEOUT_MS = 60_000


def transport_options(command: F) -> F:
    """Add the shared transport flags; the command receives `transport: TransportSettings`."""
    options = [
        click.option(
            "--mode",
            type=click.Choice(["peer", "client", "router"]),
            default="peer",
            show_default=True,
            help="zenoh session mode.",
        ),
        click.option(
            "--connect",
            multiple=True,
            metavar="ENDPOINT",
            help="Endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).",
        ),
        click.option(
            "--listen",
            multiple=True,
            metavar="ENDPOINT",
            help="Endpoint to listen on (repeatable).",
        ),
        click.option(
            "--config",
            "zenoh_config",
            type=click.Path(path_type=Path, exists=True, dir_okay=False),
            default=None,
            help="A zenoh JSON5 config file to start from.",
        ),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def transport_from_flags(flags: dict[str, Any]) -> TransportSettings:
    """Pop the transport flags out of a command's keyword arguments."""
    return TransportSettings(
        mode=flags.pop("mode"),
        connect=tuple(flags.pop("connect")),
        listen=tuple(flags.pop("listen")),
        config=flags.pop("zenoh_config"),
    )


def transport_arguments(transport: TransportSettings) -> list[str]:
    """The same settings as flags, for starting a child process."""
    arguments = ["--mode", transport.mode]
    for endpoint in transport.connect:
        arguments += ["--connect", endpoint]
    for endpoint in transport.listen:
        arguments += ["--listen", endpoint]
    if transport.config is not None:
        arguments += ["--config", str(transport.config)]
    return arguments


def zenoh_config(transport: TransportSettings) -> zenoh.Config:
    config = zenoh.Config.from_file(str(transport.config)) if transport.config else zenoh.Config()
    config.insert_json5("mode", json.dumps(transport.mode))
    if transport.config is None:
        # Peers find each other through the endpoints they are given (and gossip), never by
        # multicast, so a test troupe stays on loopback and apart from every other troupe.
        config.insert_json5("scouting/multicast/enabled", "false")
        config.insert_json5("transport/link/tx/lease", str(transport.lease_ms))
        if transport.mode == "client":
            # A client started before its router keeps trying for a while rather than fail:
            # the processes of a launch plan start on their hosts in no particular order.
            config.insert_json5("connect/timeout_ms", str(CLIENT_CONNECT_TIMEOUT_MS))
    if transport.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(transport.connect)))
    listen = transport.listen or (DEFAULT_PEER_LISTEN if transport.mode == "peer" else ())
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return config
