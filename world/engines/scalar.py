"""The scalar in-process engine: one run, every iteration recorded."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from agents.brains import Follower, Leader, make_follower, make_leader
from agents.radio import RadioLink
from agents.randomness import DecisionSource
from agents.step import listen, respond, speak
from schemas.runfiles import IterationRecord
from schemas.settings import GameSettings
from world.convergence import convergence_iteration
from world.lexicon import Table, lexicon_from_tables
from world.model import WorldModel, needs_physics
from world.poses import Pose


@dataclass
class Troupe:
    """The brains of one run, built exactly as robot processes build theirs."""

    settings: GameSettings
    leader: Leader
    followers: list[Follower]
    links: list[RadioLink]

    @classmethod
    def build(cls, settings: GameSettings) -> Troupe:
        decisions = DecisionSource(settings.seed)
        ids = settings.robot_ids
        return cls(
            settings=settings,
            leader=make_leader(settings, decisions),
            followers=[
                make_follower(settings, decisions, index=i) for i in range(1, settings.robots)
            ],
            links=[
                RadioLink(settings.radio.faults(ids[0], ids[i]), decisions, 0, i)
                for i in range(1, settings.robots)
            ],
        )


@dataclass
class GameResult:
    settings: GameSettings
    troupe: Troupe
    records: list[IterationRecord] = field(default_factory=list)
    #: Per iteration, each robot's pose when its turns were dealt, where the iteration before
    #: left it (empty where the bodies were not moved), as the world's log keeps it.
    poses: list[dict[str, Pose]] = field(default_factory=list)

    @property
    def convergence_iteration(self) -> int | None:
        return first_convergence(self.settings, self.records)

    @property
    def relearning_iterations(self) -> int | None:
        return relearning_iterations(self.settings, self.records)


def clean_radio(record: IterationRecord) -> bool:
    """Every follower decoded the word the leader said."""
    return all(word == record.word for word in record.heard)


def _converge(settings: GameSettings, records: list[IterationRecord], start: int) -> int | None:
    return convergence_iteration(
        [r.reinforcement for r in records],
        [r.cue for r in records],
        n_cues=settings.n_cues,
        start=start,
        clean=[clean_radio(r) for r in records],
        never_cued=frozenset(settings.held_out_cues),
    )


def first_convergence(settings: GameSettings, records: list[IterationRecord]) -> int | None:
    """Convergence on the first task (the iterations up to the task change, if any)."""
    return _converge(settings, records[: settings.task_change_at or len(records)], 0)


def relearning_iterations(settings: GameSettings, records: list[IterationRecord]) -> int | None:
    """Iterations from the task change to convergence on the new task."""
    change = settings.task_change_at
    if change is None:
        return None
    converged = _converge(settings, records[change:], change)
    return None if converged is None else converged - change


def play_iteration(troupe: Troupe, world: WorldModel, iteration: int) -> IterationRecord:
    settings = troupe.settings
    cue, readings = world.begin(iteration)
    speech = speak(troupe.leader, settings, iteration=iteration, cue=cue)
    ids = settings.robot_ids
    hearings = [
        listen(
            link, settings, speech.packets, iteration=iteration, light_level=readings[r].light_level
        )
        for link, r in zip(troupe.links, ids[1:], strict=True)
    ]
    responses = [
        respond(f, h, iteration=iteration) for f, h in zip(troupe.followers, hearings, strict=True)
    ]
    said = speech.decision
    follower_actions = tuple(r.action for r in responses)
    chosen: dict[str, int | None] = dict(zip(ids, (said.action, *follower_actions), strict=True))
    reinforcement = world.conclude(iteration, cue, chosen)
    troupe.leader.learn(cue, said, reinforcement)
    for follower, response in zip(troupe.followers, responses, strict=True):
        follower.learn(response.row, response.action, reinforcement)
    heard = tuple(h.utterance for h in hearings)
    return IterationRecord(
        iteration, cue, said.action, said.word, follower_actions, reinforcement, heard
    )


def play(settings: GameSettings, *, physics: bool | None = None) -> GameResult:
    """One run in this process. physics: move the bodies even where the outcome does not
    depend on them (to compare trajectories); by default only where it does."""
    troupe = Troupe.build(settings)
    ids = settings.robot_ids
    world = WorldModel(
        settings, ids, physics=needs_physics(settings) if physics is None else physics
    )
    result = GameResult(settings=settings, troupe=troupe)
    for iteration in range(1, settings.iterations + 1):
        result.records.append(play_iteration(troupe, world, iteration))
        result.poses.append(dict(world.stage))
    return result


def brain_tables(brain: Leader | Follower) -> list[Table]:
    return [(t.successes, t.tries) for t in brain.tables]


def lexicon(troupe: Troupe) -> dict[str, Any]:
    """The learned language: cue -> (action, word) for the leader, word -> action per follower."""
    followers = {
        robot_id: brain_tables(f)
        for robot_id, f in zip(troupe.settings.robot_ids[1:], troupe.followers, strict=True)
    }
    return lexicon_from_tables(
        troupe.settings,
        leader=brain_tables(troupe.leader),
        word_map=troupe.leader.word_map,
        followers=followers,
    )


def tables(troupe: Troupe) -> dict[str, dict[str, list[list[float]]]]:
    """Each robot's table rows (its tables' rows in order, if it has several)."""
    brains: dict[str, Leader | Follower] = {"leader": troupe.leader}
    brains.update(zip(troupe.settings.robot_ids[1:], troupe.followers, strict=True))
    return {
        rid: {
            "successes": [row for t in brain.tables for row in t.successes.tolist()],
            "tries": [row for t in brain.tables for row in t.tries.tolist()],
        }
        for rid, brain in brains.items()
    }


def tables_json(snapshots: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Final table snapshots (robot id -> TableSnapshot) in the in-process `tables` shape."""
    return {
        robot_id: {"successes": [list(r) for r in t.successes], "tries": [list(r) for r in t.tries]}
        for robot_id, t in snapshots.items()
    }
