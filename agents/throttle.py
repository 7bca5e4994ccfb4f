"""Doing something every N iterations, but no more often than every S seconds: checkpoints
and table snapshots, which a fast troupe would otherwise pay for more than for learning."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from agents.clock import Clock


@dataclass
class Throttle:
    every: int
    min_secs: float
    clock: Clock
    _last: float = field(default=-math.inf)

    def due(self, iteration: int) -> bool:
        """Whether to do it at this iteration (and if so, it counts as done now)."""
        if not self.every or iteration % self.every:
            return False
        now = self.clock.now()
        if now - self._last < self.min_secs:
            return False
        self._last = now
        return True
