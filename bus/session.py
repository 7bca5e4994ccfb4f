"""The zenoh bus: sessions, typed publish and subscribe, presence, bounded shutdown.

This package is the only code that imports zenoh.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from types import TracebackType
from typing import Any

import zenoh

from bus.port import BusCounters, Decoder, M, Sender
from bus.transport import zenoh_config
from schemas.messages import Message
from schemas.transport import TransportSettings

log = logging.getLogger("talkbots.bus")

#: session.close() can take 11-13 s and then raise under loss or a partition; never wait longer.
CLOSE_TIMEOUT_SECS = 5.0


def publisher_qos(*, lossy: bool) -> dict[str, Any]:
    """How a publisher sends (the bench's bare chain sends alike). Payloads are labelled JSON,
    so that generic zenoh tools show them as text. Must-deliver traffic blocks rather than drop
    and goes first; lossy traffic (dashboards' state) may drop, and its lower priority keeps it
    from stalling cues, actions and rewards. Nothing is express: a message joins the link's
    current batch, so the 32 actions a router forwards to a world in one burst, or the turns
    of an arena's round, travel in a few writes instead of one each (A/B in
    docs/benchmarks.md: no change with 3 robots, +8-10% with 32 and with populations)."""
    return {
        "encoding": zenoh.Encoding.APPLICATION_JSON,
        "congestion_control": zenoh.CongestionControl.DROP
        if lossy
        else zenoh.CongestionControl.BLOCK,
        "priority": zenoh.Priority.DATA if lossy else zenoh.Priority.DATA_HIGH,
        "express": False,
    }


class BusUnavailable(ConnectionError):
    """The session could not be opened (no router reachable in time, refused credentials)."""


class ZenohSender:
    def __init__(self, publisher: zenoh.Publisher, counters: BusCounters) -> None:
        self.publisher = publisher
        self.counters = counters

    def __call__(self, message: Message, /) -> None:
        self.publisher.put(message.model_dump_json())
        self.counters.count_sent(message.kind)  # type: ignore[attr-defined]

    def listened(self) -> bool:
        # The stub says bool; zenoh 1.10 returns a MatchingStatus, which is always truthy.
        status: Any = self.publisher.matching_status
        return bool(status.matching)


class ZenohBus:
    """One zenoh session with typed senders and subscribers. Use as a context manager."""

    def __init__(self, transport: TransportSettings, *, strict: bool = False) -> None:
        self.transport = transport
        self.counters = BusCounters(strict=strict)
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []
        self.closed_cleanly = True

    def __enter__(self) -> ZenohBus:
        try:
            self._session = zenoh.open(zenoh_config(self.transport))
        except zenoh.ZError as error:
            raise BusUnavailable(str(error).split(" at /", 1)[0]) from error
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise RuntimeError("the bus is not open")
        return self._session

    def sender(self, key: str, *, lossy: bool = False) -> Sender:
        publisher = self.session.declare_publisher(key, **publisher_qos(lossy=lossy))
        self._declared.append(publisher)
        return ZenohSender(publisher, self.counters)

    def put_raw(self, key: str, payload: bytes) -> None:
        """Put arbitrary bytes on a key, as a foreign or broken program would (for tests)."""
        self.session.put(key, payload)

    def subscribe(self, key: str, model: type[M], callback: Callable[[M], None]) -> None:
        decode = Decoder(self.counters, model)

        def on_sample(sample: zenoh.Sample) -> None:
            message = decode(sample.payload.to_bytes(), lambda: str(sample.key_expr))
            if message is not None:
                callback(message)

        # A callback subscriber: zenoh runs it in a Python thread of its own. Measured and
        # dropped: indirect=False (on zenoh's network thread) creates an OS thread for every
        # put made from the callback, and stalls the network thread while Python holds the GIL.
        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def declare_presence(self, key: str) -> None:
        self._declared.append(self.session.liveliness().declare_token(key))

    def watch_presence(self, key: str, callback: Callable[[str, bool], None]) -> None:
        def on_sample(sample: zenoh.Sample) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        self._declared.append(
            self.session.liveliness().declare_subscriber(key, on_sample, history=True)
        )

    def close(self) -> None:
        """Undeclare and close within CLOSE_TIMEOUT_SECS; a session that will not close in
        time is abandoned (closed_cleanly = False) so the process can still exit."""
        session, self._session = self._session, None
        if session is None:
            return
        declared, self._declared = self._declared, []

        def close_all() -> None:
            for entity in reversed(declared):
                try:
                    entity.undeclare()
                except zenoh.ZError as error:
                    log.debug("undeclare failed: %s", error)
            try:
                session.close()  # type: ignore[no-untyped-call]
            except zenoh.ZError as error:
                log.warning("session close failed: %s", error)

        closer = threading.Thread(target=close_all, name="zenoh-close", daemon=True)
        closer.start()
        closer.join(CLOSE_TIMEOUT_SECS)
        if closer.is_alive():
            self.closed_cleanly = False
            log.warning("zenoh session did not close within %.0f s", CLOSE_TIMEOUT_SECS)
