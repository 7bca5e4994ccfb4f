"""What a robot has been told but not yet used, by iteration: the leader's cues, the
transmissions a follower received, the world's readings, and when each turn came."""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas.messages import SensorReading


@dataclass
class Inputs:
    cue: dict[int, int] = field(default_factory=dict)
    transmission: dict[int, tuple[int, ...]] = field(default_factory=dict)
    readings: dict[int, SensorReading] = field(default_factory=dict)
    #: When (the robot's clock) each iteration's turn came: a follower acts on silence when
    #: its transmission never does.
    turn_came_at: dict[int, float] = field(default_factory=dict)

    def forget_through(self, iteration: int) -> None:
        """Drop the inputs held for iterations up to this one: they are over."""
        self.cue = {i: c for i, c in self.cue.items() if i > iteration}
        self.transmission = {i: t for i, t in self.transmission.items() if i > iteration}
        self.readings = {i: r for i, r in self.readings.items() if i > iteration}
        self.turn_came_at = {i: t for i, t in self.turn_came_at.items() if i > iteration}
