"""Transport flags (`--mode --connect --listen --config`) and the zenoh.Config built from them."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, TypeVar

import click
import zenoh

from schemas.transport import TransportSettings

F = TypeVar("F", bound=Callable[..., Any])
Mode = Literal["peer", "client", "router"]

#: A peer that is told nothing listens on loopback only, on a port the OS picks.
DEFAULT_PEER_LISTEN = ("tcp/127.0.0.1:0",)
RECONNECT_RETRY = {"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2}
#: Link buffers (zenoh's default 64 KiB each way per link): every message here is under 1 KiB
#: but a large table snapshot, which travels in fragments. In peer mode every robot holds a link
#: to every other: 8 KiB took 32 robots' peak RSS from 62-63 to 59-60 MiB each.
LINK_BUFFER_BYTES = 8192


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
        click.option(
            "--secure",
            "credentials",
            type=click.Path(path_type=Path, exists=True, file_okay=False),
            default=None,
            metavar="DIR",
            help="Mutual TLS with this process's certificate from DIR (talkbots secure init); "
            "a router also enforces DIR's access control.",
        ),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def transport_from_flags(
    flags: dict[str, Any], *, identity: str, mode: Mode | None = None
) -> TransportSettings:
    """Pop the transport flags out of a command's keyword arguments; `identity` is whose
    certificate the process shows under --secure. Bad --secure use is a one-line error."""
    transport = TransportSettings(
        mode=mode or flags.pop("mode"),
        connect=tuple(flags.pop("connect")),
        listen=tuple(flags.pop("listen")),
        config=flags.pop("zenoh_config"),
        credentials=flags.pop("credentials"),
        identity=identity,
    )
    if mode is not None:
        flags.pop("mode")
    try:
        check_secure(transport)
    except CredentialsError as error:
        raise TransportFlagError(str(error)) from error
    return transport


class TransportFlagError(click.ClickException):
    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"talkbots: error: {self.message}", err=True)


def transport_arguments(transport: TransportSettings) -> list[str]:
    """The same settings as flags, for starting a child process."""
    arguments = ["--mode", transport.mode]
    for endpoint in transport.connect:
        arguments += ["--connect", endpoint]
    for endpoint in transport.listen:
        arguments += ["--listen", endpoint]
    if transport.config is not None:
        arguments += ["--config", str(transport.config)]
    if transport.credentials is not None:
        arguments += ["--secure", str(transport.credentials)]
    return arguments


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


def _secure(config: zenoh.Config, transport: TransportSettings) -> None:
    check_secure(transport)
    folder, identity = transport.credentials, transport.identity
    assert folder is not None and identity is not None
    certificate, key = str(folder / f"{identity}.pem"), str(folder / f"{identity}.key")
    tls = {
        "root_ca_certificate": str(folder / "ca.pem"),
        # Both ends show a certificate of our CA, and a client checks the router's name.
        "enable_mtls": True,
        "verify_name_on_connect": True,
        "connect_certificate": certificate,
        "connect_private_key": key,
    }
    if transport.mode == "router":
        tls.update(listen_certificate=certificate, listen_private_key=key)
        config.insert_json5("access_control", (folder / "acl.json5").read_text(encoding="utf-8"))
    config.insert_json5("transport/link/tls", json.dumps(tls))
    # Nothing but TLS: no plain TCP listener or link beside it.
    config.insert_json5("transport/link/protocols", json.dumps(["tls"]))


def zenoh_config(transport: TransportSettings) -> zenoh.Config:
    config = zenoh.Config.from_file(str(transport.config)) if transport.config else zenoh.Config()
    config.insert_json5("mode", json.dumps(transport.mode))
    if transport.config is None:
        # Peers find each other through the endpoints they are given (and gossip), never by
        # multicast, so a test troupe stays on loopback and apart from every other troupe.
        config.insert_json5("scouting/multicast/enabled", "false")
        config.insert_json5("transport/link/tx/lease", str(transport.lease_ms))
        # Reconnect within a second of a restarted world or router coming back (zenoh's
        # default backoff grows to 4 s between attempts).
        config.insert_json5("connect/retry", json.dumps(RECONNECT_RETRY))
        config.insert_json5("transport/link/tx/batch_size", str(LINK_BUFFER_BYTES))
        config.insert_json5("transport/link/rx/buffer_size", str(LINK_BUFFER_BYTES))
        # Shared memory only carries payloads over 3 KiB (large table snapshots), and would
        # map a 16 MiB pool in a robot the first time it sent one.
        config.insert_json5("transport/shared_memory/enabled", "false")
        if transport.mode == "client":
            # A client started before its router keeps trying for a while rather than fail:
            # the processes of a launch plan start on their hosts in no particular order.
            config.insert_json5("connect/timeout_ms", str(transport.connect_timeout_ms))
    if transport.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(transport.connect)))
    listen = transport.listen or (DEFAULT_PEER_LISTEN if transport.mode == "peer" else ())
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if transport.credentials is not None:
        _secure(config, transport)
    return config
