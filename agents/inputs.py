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
        # In place: a robot holds an iteration or two, and this runs every iteration (four new
        # dicts an iteration were among a follower's larger steps in cProfile).
        for held in (self.cue, self.transmission, self.readings, self.turn_came_at):
            if held:
                for over in [i for i in held if i <= iteration]:
                    del held[over]
