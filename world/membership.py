"""Who is in the world's troupe: the robot ids it expects, the instances present of each, the
one it accepted, who said ready, who is gone and who came back; and the dashboards watching."""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass, field

from schemas.messages import Action, Status
from schemas.names import WORLD_ID
from schemas.settings import GameSettings

#: Presence tokens of dashboards: alive/dashboard-<instance>/<instance>.
OBSERVER_PREFIX = "dashboard-"
#: count(what, detail, *args): the world counts and logs what it drops or notices.
Count = Callable[..., None]
Note = Callable[..., None]


@dataclass
class Troupe:
    #: The roster, the leader first.
    expected: list[str]
    present: dict[str, list[str]] = field(default_factory=dict)
    accepted: dict[str, str] = field(default_factory=dict)
    ready: set[str] = field(default_factory=set)
    statuses: dict[str, Status] = field(default_factory=dict)
    gone: set[str] = field(default_factory=set)
    #: Robots that came back mid-run and have not said ready yet.
    returning: set[str] = field(default_factory=set)
    #: Robots that came back during the iteration in play: its inputs went out before them.
    returned_in: set[str] = field(default_factory=set)
    #: Instances of the dashboards present.
    observers: set[str] = field(default_factory=set)

    def complete(self, observers: int) -> bool:
        """Every robot id has an instance present, and `observers` dashboards watch."""
        present = all(self.present.get(r) for r in self.expected)
        return present and len(self.observers) >= observers

    def accept_first(self) -> None:
        for robot_id in self.expected:
            self.accepted[robot_id] = self.present[robot_id][0]

    def on_presence(
        self, robot_id: str, instance: str, alive: bool, *, count: Count, note: Note
    ) -> None:
        """A presence token came or went: a robot, a second instance of one, a dashboard."""
        if robot_id == WORLD_ID:
            return
        if robot_id.startswith(OBSERVER_PREFIX):
            (self.observers.add if alive else self.observers.discard)(instance)
            return
        if robot_id not in self.expected:
            count("unknown_robot", "unknown robot %r is present", robot_id)
            return
        instances = self.present.setdefault(robot_id, [])
        if alive and instance not in instances:
            instances.append(instance)
            if len(instances) > 1:
                count(
                    "duplicate_robot_id",
                    "a second robot calls itself %s (instance %s); keeping %s",
                    robot_id,
                    instance,
                    instances[0],
                )
        elif not alive and instance in instances:
            instances.remove(instance)
            if self.accepted.get(robot_id) == instance:
                self.gone.add(robot_id)
                note("robot %s left", robot_id)
        self._accept_returning(robot_id, count=count, note=note)

    def _accept_returning(self, robot_id: str, *, count: Count, note: Note) -> None:
        """A robot whose accepted instance left, and that is present again (restarted), is
        accepted as its new instance and is to be told to start again."""
        instances = self.present.get(robot_id, [])
        if robot_id not in self.gone or not instances:
            return
        self.accepted[robot_id] = instances[-1]
        self.gone.discard(robot_id)
        self.ready.discard(robot_id)
        self.returned_in.add(robot_id)
        self.returning.add(robot_id)
        count("robot_returned", "robot %s is back as instance %s", robot_id, instances[-1])

    def on_status(self, status: Status, *, count: Count) -> bool:
        """A robot's status: taken (True) from the accepted instance of an expected robot."""
        if status.robot not in self.expected:
            count("unknown_robot", "status from unknown robot %r", status.robot)
            return False
        accepted = self.accepted.get(status.robot)
        if accepted is not None and status.instance != accepted:
            count("duplicate_robot_id", "status from a second %s", status.robot)
            return False
        self.statuses[status.robot] = status
        if status.state == "ready":
            self.ready.add(status.robot)
            self.returning.discard(status.robot)
        return True

    def awaited(self, acted: Collection[str]) -> list[str]:
        """The robots whose action the world still waits for: not the ones that are gone
        (the run goes on without them) nor one that came back during this iteration."""
        skip = self.gone | self.returned_in
        return [r for r in self.expected if r not in acted and r not in skip]

    def all_acted(self, acted: Collection[str]) -> bool:
        """Whether no action is awaited any more; counting first, so that each of 32 actions
        does not walk the troupe."""
        skip = self.gone | self.returned_in
        return len(acted) + len(skip) >= len(self.expected) and not self.awaited(acted)

    def away(self) -> list[str]:
        """Robots gone or back but not ready yet."""
        return sorted(self.gone | self.returning)

    def refusal(
        self, action: Action, *, iteration: int, acted: Collection[str], settings: GameSettings
    ) -> tuple[object, ...] | None:
        """Why the world drops an action (counter, log line, its arguments), or None."""
        robot_id, actions = action.robot, settings.n_actions
        if robot_id not in self.expected:
            return ("unknown_robot", "action from unknown robot %r", robot_id)
        if action.instance != self.accepted.get(robot_id):
            detail = "action from an unaccepted %s (instance %s)"
            return ("duplicate_robot_id", detail, robot_id, action.instance)
        if action.iteration < iteration:
            return (
                "stale_action",
                "action of %s for past iteration %d",
                robot_id,
                action.iteration,
            )
        if action.iteration > iteration:
            detail = "action of %s for future iteration %d"
            return ("future_action", detail, robot_id, action.iteration)
        if robot_id in acted:
            return ("duplicate_action", "second action of %s", robot_id)
        if action.action >= actions:
            return ("invalid_action", "%s chose action %d of %d", robot_id, action.action, actions)
        leads = robot_id == self.expected[0]
        if leads and (action.word is None or action.word >= settings.n_words):
            return ("invalid_action", "leader said word %s", action.word)
        return None
