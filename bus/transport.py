"""The zenoh.Config a process opens its session with, built from its TransportSettings."""

from __future__ import annotations

import json
import socket

import zenoh

from schemas.transport import TransportSettings, check_secure

#: A peer that is told nothing listens on loopback only, on a port the OS picks.
DEFAULT_PEER_LISTEN = ("tcp/127.0.0.1:0",)
RECONNECT_RETRY = {"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2}
#: Link buffers (zenoh's default 64 KiB each way per link): every message here is under 1 KiB
#: but a large table snapshot, which travels in fragments. In peer mode every robot holds a link
#: to every other: 8 KiB took 32 robots' peak RSS from 62-63 to 59-60 MiB each.
LINK_BUFFER_BYTES = 8192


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


def free_port() -> int:
    """A TCP port on 127.0.0.1 that the OS says is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def with_known_listen(transport: TransportSettings) -> TransportSettings:
    """The transport of a peer that must say where it listens (a world started by hand): one
    given no endpoint listens on a port chosen now instead of one zenoh picks and keeps to
    itself."""
    if transport.listen or transport.mode != "peer":
        return transport
    return transport.model_copy(update={"listen": (f"tcp/127.0.0.1:{free_port()}",)})
