"""Letting the troupe in and out: waiting until every robot is present and ready, taking a
robot that came back (a restart) in again, pausing while one is gone, and at the end the stop,
repeated until every robot's final messages are in. The world node's one lock and
condition, its stop, and waiting by its clock are here too, as `Waits`."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from agents.clock import Clock
from agents.logs import IterationLog
from schemas.processes import WorldOptions
from world.finals import Finals
from world.membership import Troupe

START_RESEND_SECS = 0.5


@dataclass
class Waits:
    clock: Clock
    changed: threading.Condition = field(default_factory=threading.Condition)
    stop: threading.Event = field(default_factory=threading.Event)

    def until(self, deadline: float) -> bool:
        """Wait for a change until the deadline (under the lock); False if it has passed."""
        remaining = deadline - self.clock.now()
        if remaining <= 0:
            return False
        self.clock.wait(self.changed, remaining)
        return True


class Admission:
    def __init__(
        self,
        troupe: Troupe,
        waits: Waits,
        options: WorldOptions,
        log: IterationLog,
        *,
        send_start: Callable[[int | None], None],
        resend_turns: Callable[[list[str]], None],
    ) -> None:
        self.troupe = troupe
        self.waits = waits
        self.options = options
        self.log = log
        self._send_start = send_start
        self._resend_turns = resend_turns
        #: When to tell returning robots to start again.
        self.resend_at = 0.0
        #: Seconds the world spent paused for absent robots.
        self.paused_secs = 0.0
        #: Epoch seconds when the troupe was ready.
        self.ready_at: float | None = None

    def wait_for_troupe(self, timeout_secs: float, *, playing: int | None) -> bool:
        """Accept the first instance of every robot id, tell them to start, wait until all are
        ready. False if the troupe is not complete in time (or a stop was requested)."""
        waits, troupe = self.waits, self.troupe
        deadline = waits.clock.now() + timeout_secs
        with waits.changed:
            while not troupe.complete(self.options.observers):
                if waits.stop.is_set() or not waits.until(deadline):
                    return False
            troupe.accept_first()
        # Robots answer a start with "ready" once they see the whole troupe; repeat the start
        # now and then in case a robot's subscriptions reached the world after it went out.
        with waits.changed:
            resend_at = 0.0
            while troupe.ready != set(troupe.expected):
                now = waits.clock.now()
                if waits.stop.is_set() or now >= deadline:
                    return False
                if now >= resend_at:
                    self._send_start(playing)
                    resend_at = now + START_RESEND_SECS
                waits.until(min(deadline, resend_at))
        self.ready_at = time.time()
        self.log.info("troupe of %d ready", len(troupe.expected))
        return True

    def restart_returned(self, iteration: int, *, inputs: bool = True) -> None:
        """Tell a returned robot (and everyone, for the new roster) to take up the run, and
        give it this iteration's inputs again (others drop them as duplicates)."""
        now = self.waits.clock.now()
        if not self.troupe.returning or now < self.resend_at:
            return
        self.resend_at = now + START_RESEND_SECS
        self._send_start(iteration)
        if inputs:
            self._resend_turns(sorted(self.troupe.returning))

    def wait_restarting(self, deadline: float) -> bool:
        """Wait for a change, waking in time to tell returning robots again; False once the
        deadline has passed (under the lock)."""
        wake = min(deadline, self.resend_at) if self.troupe.returning else deadline
        return self.waits.until(wake) or self.waits.clock.now() < deadline

    def pause_while_absent(self, iteration: int, *, send_held: Callable[[], None]) -> None:
        """With absent = "pause": wait, before an iteration, for gone robots to come back."""
        if self.options.absent != "pause":
            return
        waits, troupe = self.waits, self.troupe
        with waits.changed:
            if not troupe.away():
                return
            send_held()
            self.log.warning("pausing: %s gone", ", ".join(troupe.away()))
            paused = waits.clock.now()
            deadline = paused + self.options.absent_timeout_secs
            # Until every robot is back and has said ready (so it hears the next iteration).
            while troupe.away() and not waits.stop.is_set():
                self.restart_returned(iteration, inputs=False)
                if not self.wait_restarting(deadline):
                    break
            waited = waits.clock.now() - paused
            self.paused_secs += waited
            if troupe.gone:
                gone = ", ".join(sorted(troupe.gone))
                self.log.warning("going on without %s after %.0f s", gone, waited)
            else:
                self.log.warning("resuming after %.2f s", waited)

    def release(
        self,
        finals: Finals,
        *,
        wait_secs: float,
        send_stop: Callable[[tuple[str, ...]], None],
    ) -> None:
        """Tell every robot to stop, acknowledging those whose final messages are in, until
        all are (or wait_secs pass): the stop goes out again whenever another robot's finals
        are in, so each leaves as soon as the world holds them, and now and then in case one
        was lost."""
        waits, expected = self.waits, self.troupe.expected
        deadline = waits.clock.now() + wait_secs
        with waits.changed:
            told: tuple[str, ...] | None = None
            resend_at = 0.0
            while True:
                done = tuple(r for r in expected if finals.complete(r, self.troupe.statuses))
                if done != told or waits.clock.now() >= resend_at:
                    send_stop(done)
                    told, resend_at = done, waits.clock.now() + START_RESEND_SECS
                if len(done) == len(expected):
                    return
                if waits.clock.now() >= deadline:
                    self.log.warning("final tables missing from %s", finals.missing_tables())
                    return
                waits.until(min(deadline, resend_at))
