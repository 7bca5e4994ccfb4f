"""What every process on the bus does the same way: its exit codes, ending on a signal, and
leaving when its session will not close."""

from __future__ import annotations

import logging
import os
import signal
from collections.abc import Callable
from types import FrameType

from bus.session import ZenohBus

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130
#: The signals that end a process: Ctrl-C, a service manager's stop, a closed terminal.
ENDING_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def on_signals(callback: Callable[[], None]) -> None:
    def handler(signum: int, frame: FrameType | None) -> None:
        callback()

    for signum in ENDING_SIGNALS:
        signal.signal(signum, handler)


def exit_now_if_stuck(bus: ZenohBus, code: int) -> int:
    """A session that would not close keeps the interpreter from exiting; leave anyway."""
    if not bus.closed_cleanly:
        logging.shutdown()
        os._exit(code)
    return code
