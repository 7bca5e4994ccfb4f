"""Who a robot sees on the bus: the instances present of each robot id and of the world, the
roster the world started it with, and since when the world has been gone."""

from __future__ import annotations

from dataclasses import dataclass, field

from agents.clock import Clock
from schemas.names import LEADER_ID, WORLD_ID


@dataclass
class Presence:
    clock: Clock
    present: dict[str, set[str]] = field(default_factory=dict)
    #: robot id -> the instance the world accepted (from its start).
    roster: dict[str, str] = field(default_factory=dict)
    #: Since when no world has been present (a crash, a restart, a partition), if it left.
    world_absent_since: float | None = None

    def seen(self, robot_id: str, instance: str, alive: bool, *, playing: bool) -> str | None:
        """A token came or went; "back" or "left" when it was the world's (left: only while
        playing, when its absence matters)."""
        instances = self.present.setdefault(robot_id, set())
        if alive:
            instances.add(instance)
            if robot_id == WORLD_ID and self.world_absent_since is not None:
                self.world_absent_since = None
                return "back"
        else:
            instances.discard(instance)
            if robot_id == WORLD_ID and not instances and playing:
                self.world_absent_since = self.clock.now()
                return "left"
        return None

    def other_instance(
        self, robot_id: str, instance: str, roster: dict[str, str] | None
    ) -> str | None:
        """The instance the world plays `robot_id` as, if it is not `instance` (by this start's
        roster, or else the last one seen): then the world's word about that id is not meant
        for this instance."""
        accepted = (roster or self.roster).get(robot_id)
        return None if accepted in (None, instance) else accepted

    def everyone(self) -> bool:
        """Every robot of the roster, and the world, is present."""
        return all(self.present.get(r) for r in (*self.roster, WORLD_ID))

    def world_present(self) -> bool:
        return bool(self.present.get(WORLD_ID))

    def leader_present(self, leader_id: str = LEADER_ID) -> bool:
        return bool(self.present.get(leader_id))

    def world_gone(self, *, grace_secs: float) -> bool:
        """The world left more than grace_secs ago and has not come back."""
        since = self.world_absent_since
        return since is not None and self.clock.now() - since > grace_secs
