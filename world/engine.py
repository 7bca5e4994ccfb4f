"""The scalar in-process engine: one run, every iteration recorded."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.brains import FollowerBrain, LeaderBrain, decode_pair
from agents.radio import RadioLink, encode_word
from agents.randomness import DecisionSource
from agents.sensing import context_name, light_context
from schemas.settings import GameSettings, action_name, robot_ids, word_name
from world.convergence import convergence_iteration
from world.model import WorldModel, needs_physics
from world.physics import Pose


@dataclass(frozen=True)
class IterationRecord:
    """One iteration. heard: per follower, the word it decoded (None: nothing heard whole)."""

    iteration: int
    cue: int
    leader_action: int
    word: int
    follower_actions: tuple[int, ...]
    reinforcement: int
    heard: tuple[int | None, ...] = ()

    @classmethod
    def from_json(cls, entry: dict[str, Any]) -> IterationRecord:
        return cls(
            iteration=entry["iteration"],
            cue=entry["cue"],
            leader_action=entry["leader_action"],
            word=entry["word"],
            follower_actions=tuple(entry["follower_actions"]),
            reinforcement=entry["reinforcement"],
            heard=tuple(entry["heard"]),
        )

    def as_json(self) -> dict[str, Any]:
        return {
            "iteration": self.iteration,
            "cue": self.cue,
            "leader_action": self.leader_action,
            "word": self.word,
            "follower_actions": list(self.follower_actions),
            "heard": list(self.heard),
            "reinforcement": self.reinforcement,
        }


@dataclass
class Troupe:
    """The brains of one run, built exactly as robot processes build theirs."""

    settings: GameSettings
    leader: LeaderBrain
    followers: list[FollowerBrain]
    links: list[RadioLink]

    @classmethod
    def build(cls, settings: GameSettings) -> Troupe:
        decisions = DecisionSource(settings.seed)
        ids = robot_ids(settings.robots)
        return cls(
            settings=settings,
            leader=LeaderBrain(settings, decisions),
            followers=[
                FollowerBrain(settings, decisions, index=i) for i in range(1, settings.robots)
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
    #: Per iteration, each robot's pose after it (empty where the bodies were not moved).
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
    said = troupe.leader.decide(iteration, cue)
    packets = encode_word(said.word, words=settings.n_words)
    heard = tuple(
        link.receive(packets, iteration=iteration, words=settings.n_words) for link in troupe.links
    )
    ids = robot_ids(settings.robots)
    contexts = [
        light_context(readings[robot_id].light_level, contexts=settings.contexts)
        for robot_id in ids[1:]
    ]
    follower_actions = tuple(
        f.decide(iteration, h, c) for f, h, c in zip(troupe.followers, heard, contexts, strict=True)
    )
    chosen: dict[str, int | None] = dict(zip(ids, (said.action, *follower_actions), strict=True))
    reinforcement = world.conclude(iteration, cue, chosen)
    troupe.leader.learn(cue, said, reinforcement)
    for follower, h, c, action in zip(
        troupe.followers, heard, contexts, follower_actions, strict=True
    ):
        follower.learn(follower.row(h, c), action, reinforcement)
    return IterationRecord(
        iteration, cue, said.action, said.word, follower_actions, reinforcement, heard
    )


def play(settings: GameSettings, *, physics: bool | None = None) -> GameResult:
    """One run in this process. physics: move the bodies even where the outcome does not
    depend on them (to compare trajectories); by default only where it does."""
    troupe = Troupe.build(settings)
    ids = robot_ids(settings.robots)
    world = WorldModel(
        settings, ids, physics=needs_physics(settings) if physics is None else physics
    )
    result = GameResult(settings=settings, troupe=troupe)
    for iteration in range(1, settings.iterations + 1):
        result.records.append(play_iteration(troupe, world, iteration))
        poses = {r: world.pose(r) for r in ids}
        result.poses.append({r: p for r, p in poses.items() if p is not None})
    return result


def learned_choice(successes: np.ndarray, tries: np.ndarray) -> int | None:
    """The choice a table has learned for one row: the best success rate among tried choices,
    more successes breaking ties; None while nothing in the row has ever succeeded."""
    if not np.any(successes > 0):
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(tries > 0, successes / tries, -1.0)
    best = np.flatnonzero(rate >= rate.max() - 1e-12)
    return int(best[np.argmax(successes[best])])


Table = tuple[np.ndarray, np.ndarray]


def lexicon(troupe: Troupe) -> dict[str, Any]:
    """The learned language: cue -> (action, word) for the leader, word -> action per follower."""
    followers = {
        robot_id: (f.learner.successes, f.learner.tries)
        for robot_id, f in zip(robot_ids(troupe.settings.robots)[1:], troupe.followers, strict=True)
    }
    leader = troupe.leader
    return lexicon_from_tables(
        troupe.settings,
        leader=(leader.learner.successes, leader.learner.tries),
        word_map=leader.word_map,
        followers=followers,
    )


def lexicon_from_tables(
    settings: GameSettings,
    *,
    leader: Table,
    word_map: tuple[int, ...] | None,
    followers: dict[str, Table],
) -> dict[str, Any]:
    words = settings.n_words
    leader_rows: list[dict[str, Any]] = []
    for cue in range(settings.n_cues):
        choice = learned_choice(leader[0][cue], leader[1][cue])
        if choice is None:
            leader_rows.append({"cue": cue, "action": None, "word": None})
            continue
        if word_map is None:
            action, word = decode_pair(choice, settings.n_actions)
        else:
            action, word = choice, word_map[choice]
        leader_rows.append(
            {"cue": cue, "action": action_name(action), "word": word_name(word, words)}
        )
    follower_rows: dict[str, list[dict[str, Any]]] = {}
    per_context = words + 1
    for robot_id, (successes, tries) in followers.items():
        rows = []
        for row in range(len(successes)):
            context, heard = divmod(row, per_context)
            if heard >= words and not np.any(tries[row] > 0):
                continue  # silence never happened
            act = learned_choice(successes[row], tries[row])
            entry = {
                "word": word_name(heard, words) if heard < words else "(silence)",
                "action": None if act is None else action_name(act),
            }
            if settings.contexts > 1:
                entry["context"] = context_name(context, contexts=settings.contexts)
            rows.append(entry)
        follower_rows[robot_id] = rows
    return {"leader": leader_rows, "followers": follower_rows}


def tables(troupe: Troupe) -> dict[str, dict[str, list[list[float]]]]:
    learners = {"leader": troupe.leader.learner}
    learners.update(
        {
            rid: f.learner
            for rid, f in zip(robot_ids(troupe.settings.robots)[1:], troupe.followers, strict=True)
        }
    )
    return {
        rid: {"successes": learner.successes.tolist(), "tries": learner.tries.tolist()}
        for rid, learner in learners.items()
    }


def tables_json(snapshots: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Final table snapshots (robot id -> TableSnapshot) in the in-process `tables` shape."""
    return {
        robot_id: {"successes": [list(r) for r in t.successes], "tries": [list(r) for r in t.tries]}
        for robot_id, t in snapshots.items()
    }
