"""The world of one run, shared by the world process and the in-process engine.

Each iteration: `begin` sets the scene (places bodies where the scenario says), picks the cue and
reads every robot's sensors; `conclude` drives the bodies with the robots' actions for the
interval and says what the reinforcement is. Both are pure functions of the seed and of the
actions received, so a distributed run and an in-process run see the same world.

Where nothing the robots read or are judged by depends on the bodies, a model made with
`defer_motion` judges at once and drives the bodies later, when `move_deferred` is called: the
world process does it while the robots decide the next iteration. The bodies go through the
same steps either way, so `stage` (where they stood when an iteration's turns were dealt, what
the log keeps) is the same.
"""

from __future__ import annotations

import math

from agents.randomness import WORLD, DecisionSource, Purpose
from schemas.messages import SensorReading
from schemas.names import MANNERS
from schemas.runfiles import LogEntry
from schemas.settings import GameSettings
from schemas.task import Task
from world.judge import observed_action
from world.physics import INTERVAL_SECS, Arena, column_poses, zone_named
from world.poses import Pose, PoseTable
from world.task import draw_cue, task_reinforcement

#: bright-dark-warm: a longer interval, so one action can carry a robot into the next zone.
ZONE_INTERVAL_SECS = 3.0
START_X_M = {"bright": 0.7, "dark": 1.7}
START_HEADING_RAD = {"bright": 0.0, "dark": math.pi}
GOAL = {"bright": "dark", "dark": "warm"}
#: context-words: the two behaviours (cues) of each zone.
ZONE_CUES = {"bright": (0, 1), "dark": (2, 3)}


#: What a robot reads where the bodies are not moved.
EMPTY_READING = SensorReading()


def needs_physics(settings: GameSettings) -> bool:
    """Whether the game's outcome depends on the bodies (so the in-process engine must move
    them too); the instructors of the paper and of the compositional scenario only look at the
    choices."""
    return settings.scenario not in ("paper", "compositional") or any(
        task.judge == "motion" for task in (settings.first_task, settings.new_task) if task
    )


def motion_can_wait(settings: GameSettings) -> bool:
    """Whether the bodies may be moved after an iteration is judged, as late as the next
    iteration's turns: nothing judged, no cue and no reading depends on where they are."""
    return not needs_physics(settings) and not settings.robots_read_sensors


class WorldModel:
    def __init__(
        self,
        settings: GameSettings,
        robot_ids: list[str],
        *,
        physics: bool,
        defer_motion: bool = False,
    ) -> None:
        self.settings = settings
        self.robot_ids = robot_ids
        self.decisions = DecisionSource(settings.seed)
        interval = ZONE_INTERVAL_SECS if settings.scenario == "bright-dark-warm" else INTERVAL_SECS
        self.arena = (
            Arena(
                robot_ids,
                seed=settings.seed,
                interval_secs=interval,
                bump_switches=settings.robots_read_sensors,
            )
            if physics
            else None
        )
        self.zone = "bright"
        #: Where the bodies stood when the current iteration's turns were dealt.
        self.stage = PoseTable.of({})
        self.defers_motion = defer_motion and self.arena is not None and motion_can_wait(settings)
        #: The actions of the iteration judged last, while the bodies wait to be driven by them.
        self._deferred: dict[str, int | None] | None = None
        #: A task set by a change-task control message, in force from the next iteration.
        self.task_override: Task | None = None
        self.training_cues = settings.training_cues

    def begin(
        self, iteration: int, *, readings: bool = True
    ) -> tuple[int, dict[str, SensorReading]]:
        """Set the scene of an iteration: the cue and (unless told not to) every robot's
        readings."""
        settings = self.settings
        if settings.scenario in ("paper", "compositional"):
            drawn = draw_cue(self.decisions, iteration=iteration, cues=len(self.training_cues))
            cue = self.training_cues[drawn]
        elif settings.scenario == "context-words":
            lit = self.decisions.uniform(WORLD, iteration, Purpose.PLACEMENT) < 0.5
            self.zone = "bright" if lit else "dark"
            self._place_troupe(x_m=0.5 if lit else 1.5, heading_rad=0.0)
            pair = ZONE_CUES[self.zone]
            cue = pair[min(int(self.decisions.uniform(WORLD, iteration, Purpose.CUE) * 2), 1)]
        else:
            self._place_troupe(x_m=START_X_M[self.zone], heading_rad=START_HEADING_RAD[self.zone])
            cue = 0 if self.zone == "bright" else 1
        if self.arena is not None and self._deferred is None:
            self.stage = self.arena.poses()
        if not readings:
            return cue, {}
        infrared = self.arena.infrared_counts() if self.arena is not None else {}
        return cue, {
            r: self.read(r, iteration, index, infrared=infrared.get(r, 0))
            for index, r in enumerate(self.robot_ids)
        }

    def _place_troupe(self, *, x_m: float, heading_rad: float) -> None:
        if self.arena is None:
            return
        poses = column_poses(len(self.robot_ids), x_m=x_m, heading_rad=heading_rad)
        for robot_id, pose in zip(self.robot_ids, poses, strict=True):
            self.arena.place(robot_id, pose)

    def read(self, robot_id: str, iteration: int, index: int, *, infrared: int) -> SensorReading:
        arena = self.arena
        if arena is None:
            return EMPTY_READING
        motion = arena.motion[robot_id]
        zone = arena.zone_of(robot_id)
        light = zone.light_level if zone else 0.0
        heat = zone.heat_level if zone else 0.0
        if self.settings.sensor_noise > 0:
            light += self.settings.sensor_noise * self._gaussian(index, iteration, 0)
            heat += self.settings.sensor_noise * self._gaussian(index, iteration, 2)
        # Built by the world from its own physics every iteration: no validation.
        return SensorReading.model_construct(
            **vars(motion), light_level=light, heat_level=heat, infrared_robots=infrared
        )

    def _gaussian(self, index: int, iteration: int, slot: int) -> float:
        # Box-Muller from two counter-based uniforms.
        u1 = self.decisions.uniform(index, iteration, Purpose.SENSOR_NOISE, slot)
        u2 = self.decisions.uniform(index, iteration, Purpose.SENSOR_NOISE, slot + 1)
        return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)

    def conclude(self, iteration: int, cue: int, chosen: dict[str, int | None]) -> int:
        """Move the bodies with the chosen actions and judge the iteration: 1 or 0."""
        arena = self.arena
        task = self.task_override or self.settings.task_at(iteration)
        # A task changed by control mid-run may judge by motion: then the bodies move now.
        if self.defers_motion and task.judge != "motion":
            self._deferred = chosen
        elif arena is not None:
            self._drive(arena, chosen)
        if self.settings.scenario == "bright-dark-warm":
            assert arena is not None
            goal = zone_named(GOAL[self.zone])
            reached = all(arena.zone_of(r) == goal for r in self.robot_ids)
            self.zone = "dark" if reached and self.zone == "bright" else "bright"
            return int(reached)
        actions = [chosen[r] for r in self.robot_ids]
        if task.judge == "motion" and arena is not None:
            actions = [
                None
                if chosen[r] is None
                else observed_action(
                    self.stage[r], arena.pose(r), interval_secs=arena.interval_secs
                )
                for r in self.robot_ids
            ]
        return task_reinforcement(task, cue, actions)

    def move_deferred(self) -> None:
        """Drive the bodies with the actions judged last, if they wait: the iteration's stage."""
        chosen, self._deferred = self._deferred, None
        if chosen is not None and self.arena is not None:
            self._drive(self.arena, chosen)
            self.stage = self.arena.poses()

    def _drive(self, arena: Arena, chosen: dict[str, int | None]) -> None:
        composition = self.settings.composition
        if composition is None:
            arena.apply(chosen)
            return
        # A compositional action is a motion done in a manner: at that manner's speed.
        modifiers = composition[1]
        motions = {r: None if a is None else a // modifiers for r, a in chosen.items()}
        speeds = {r: MANNERS[a % modifiers][1] for r, a in chosen.items() if a is not None}
        arena.apply(motions, speeds=speeds)

    def restore(self, entries: list[LogEntry]) -> None:
        """Take up a run from its log: the bodies where the last iteration left them (where
        they stood at its turns, driven by its actions), and the zone the troupe is in
        (bright-dark-warm moves on from bright after each success...)."""
        if self.arena is not None and entries:
            last = entries[-1]
            for robot_id, (x_m, y_m, heading_rad) in last.poses.items():
                if robot_id in self.robot_ids:
                    self.arena.place(robot_id, Pose(x_m, y_m, heading_rad))
            acted = (last.leader_action, *last.follower_actions)
            chosen = {
                r: (a if a >= 0 else None) for r, a in zip(self.robot_ids, acted, strict=False)
            }
            if self.defers_motion:
                self._deferred = chosen
            else:
                self._drive(self.arena, chosen)
        for entry in entries:
            # A task changed by control mid-run is in the log from the iteration it first
            # judged: a resumed world judges by it too.
            changed = entry.changed_task()
            if changed is not None:
                self.task_override = changed
        if self.settings.scenario == "bright-dark-warm":
            for entry in entries:
                reached = entry.reinforcement == 1
                self.zone = "dark" if reached and self.zone == "bright" else "bright"

    def pose(self, robot_id: str) -> Pose | None:
        return None if self.arena is None else self.arena.pose(robot_id)
