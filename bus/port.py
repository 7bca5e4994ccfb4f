"""What nodes need from a bus. The zenoh bus and the in-memory fake both provide it."""

from __future__ import annotations

import logging
import threading
from collections import Counter
from collections.abc import Callable
from typing import Generic, Protocol, TypeVar

from pydantic import ValidationError

from schemas.messages import Message

M = TypeVar("M", bound=Message)
log = logging.getLogger("talkbots.bus")

#: Log the first rejections of a key in full, then one line in this many, so a flood of bad
#: payloads is visible without drowning the log.
LOG_EVERY_NTH_REJECTION = 1000


class Sender(Protocol):
    def __call__(self, message: Message, /) -> None: ...

    def listened(self) -> bool:
        """Whether anyone subscribes to this sender's key now: a message nobody would get
        need not be built at all."""
        ...


class BusPort(Protocol):
    counters: BusCounters

    def sender(self, key: str, *, lossy: bool = False) -> Sender: ...

    def subscribe(self, key: str, model: type[M], callback: Callable[[M], None]) -> None: ...

    def declare_presence(self, key: str) -> None: ...

    def watch_presence(self, key: str, callback: Callable[[str, bool], None]) -> None: ...


class BusCounters:
    """Messages sent, received and rejected, by kind; thread-safe."""

    def __init__(self, *, strict: bool = False) -> None:
        self.strict = strict
        self._lock = threading.Lock()
        self.sent: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()
        self.first_error: Exception | None = None

    def count_sent(self, kind: str) -> None:
        with self._lock:
            self.sent[kind] += 1

    def count_received(self, kind: str) -> None:
        with self._lock:
            self.received[kind] += 1

    def count_rejected(self, key: str, kind: str, error: Exception) -> None:
        with self._lock:
            self.rejected[kind] += 1
            total = self.rejected[kind]
            if self.first_error is None:
                self.first_error = error
        if total <= 10 or total % LOG_EVERY_NTH_REJECTION == 0:
            log.warning("rejected payload #%d on %s: %s", total, key, one_line(error))
        if self.strict:
            raise error

    def as_dict(self) -> dict[str, dict[str, int]]:
        with self._lock:
            return {
                "sent": dict(self.sent),
                "received": dict(self.received),
                "rejected": dict(self.rejected),
            }


def one_line(error: Exception) -> str:
    if isinstance(error, ValidationError):
        first = error.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "payload"
        return f"{where}: {first['msg']} ({error.error_count()} errors)"
    return str(error).splitlines()[0] if str(error) else type(error).__name__


class Decoder(Generic[M]):
    """Validates the payloads of one subscription at the edge: the message, or None after
    counting the rejection. The key is asked for only to report a rejection."""

    def __init__(self, counters: BusCounters, model: type[M]) -> None:
        self.counters = counters
        self.kind: str = model.model_fields["kind"].default
        self.validate: Callable[[bytes], M] = model.model_validate_json

    def __call__(self, payload: bytes, key: Callable[[], str]) -> M | None:
        try:
            message = self.validate(payload)
        except ValidationError as error:
            self.counters.count_rejected(key(), self.kind, error)
            return None
        self.counters.count_received(self.kind)
        return message
