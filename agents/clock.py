"""Time as the nodes see it: passed in, so that a test drives it. The nodes ask a clock the
time and wait on it; nothing else in their logic reads the wall clock."""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds on a monotonic scale."""
        ...

    def wait(self, condition: threading.Condition, timeout_secs: float) -> None:
        """Wait on `condition` (held by the caller) until notified or timeout_secs pass."""
        ...

    def sleep(self, event: threading.Event, timeout_secs: float) -> bool:
        """Wait until `event` is set or timeout_secs pass; whether it is set."""
        ...


class WallClock:
    """The machine's monotonic clock: what processes run on."""

    def now(self) -> float:
        return time.monotonic()

    def wait(self, condition: threading.Condition, timeout_secs: float) -> None:
        condition.wait(timeout_secs)

    def sleep(self, event: threading.Event, timeout_secs: float) -> bool:
        return event.wait(timeout_secs)


class ManualClock:
    """A clock that moves only when told, or when someone waits on it: a wait jumps to its
    end at once. With the in-memory bus, where every message is handled before its send
    returns, nothing can happen during a wait that had not happened before it, so a test
    of timeouts runs instantly and always the same way."""

    def __init__(self, start_secs: float = 1000.0) -> None:
        self._now = start_secs
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self._now

    def advance(self, secs: float) -> None:
        with self._lock:
            self._now += max(0.0, secs)

    def wait(self, condition: threading.Condition, timeout_secs: float) -> None:
        self.advance(timeout_secs)

    def sleep(self, event: threading.Event, timeout_secs: float) -> bool:
        if not event.is_set():
            self.advance(timeout_secs)
        return event.is_set()


WALL_CLOCK = WallClock()
